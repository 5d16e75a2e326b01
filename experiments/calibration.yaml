version: 1
report:
  title: "Camera calibration from two synthetic ColorChecker photographs (Nikon D5100, lamps A and D65)"
description: >
  Calibrate a camera from synthetic ColorChecker photographs: the Nikon D5100 (NPL data)
  photographed under CIE A and D65 as 16-bit sRGB PNGs with 0.5% shot and 0.1% read noise;
  the calibration sees only the files, the lamps and the exposures, finds the response curve
  from the grey patches and fits the sensitivities in the PCA prior of the other cameras.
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
  response: {greys: {order: 5}}
  basis: {prior: {components: 2, cameras: ../data/cameras, exclude: [rawtoaces_nikon_d5100.csv]}}
  wavelengths: [400, 720, 10]
  reference_camera: ../data/cameras/rawtoaces_nikon_d5100.csv
