version: 1
report:
  title: "Camera calibration from two synthetic ColorChecker photographs (Nikon D5100, lamps A and D65)"
description: >
  Calibrate a camera from synthetic ColorChecker photographs: the Nikon D5100 (NPL data)
  photographed under CIE A and D65 as 16-bit sRGB PNGs with 0.5% shot and 0.1% read noise;
  the calibration sees only the files, the lamps and the exposures, and finds the response
  curve jointly with the sensitivities from every patch of both photographs, the
  sensitivities in the PCA prior of the other cameras plus a smooth residual.
spectra:
  A: {cie: A}
  D65: {cie: D65}
photograph:
  camera: ../data/cameras/rawtoaces_nikon_d5100.csv
  lamps: [A, D65]
  chart: ohta
  white_level: 0.85
  noise: {shot: 0.005, read: 0.001}
  response: srgb
  format: png16
  size: [480, 330]
  seed: 1
calibrate:
  photos: photograph
  chart: ohta
  # The response from every patch (a monotone spline fitted with the sensitivities), and
  # the prior plus a smooth residual. With the greys' polynomial and the plain prior the
  # curves came out at 6.2/2.0/3.5 % (R/G/B) but the residuals exceeded the noise (χ² 5165
  # on 135 degrees of freedom: flagged "outside the prior"); with these, 3.4/1.7/7.4 %
  # and residuals within the noise.
  response: {joint: {}}
  basis: {prior_residual: {components: 2, step_nm: 10, cameras: ../data/cameras, exclude: [rawtoaces_nikon_d5100.csv]}}
  wavelengths: [400, 720, 10]
  reference_camera: ../data/cameras/rawtoaces_nikon_d5100.csv
