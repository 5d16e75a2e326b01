version: 1
description: >
  The photo-matching study: find the Phong exponent of a glossy sphere from a photograph.
  A tabletop scene (a ColorChecker Classic of N. Ohta's measured reflectances at its real
  size, a glossy grey sphere, a BK7 glass ball, a diffuse table and walls) lit by a
  recessed LED downlight's measured IES distribution with an incandescent 2856 K spectrum,
  seen by a 35 mm thin-lens camera at f/8. The photographs come from the `photograph`
  stage: two chart photographs (CIE A and D65), sRGB-encoded, calibrate the camera's
  sensitivities (a fine basis with cross-validated smoothness); one photograph of the scene, made with a
  Phong exponent only that stage knows, is compared with the renders through the calibrated
  camera at nine log-spaced exponents, over the sphere and the chart's patches.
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
  scene:
    truth: {scene.materials.ball.phong.exponent: 180}
    spp: 512
    white_level: 0.9
    # The brightest pixel (the sphere's highlight) at 90 % of clipping: a clipped highlight
    # would hide the lobe's peak, which is what tells the exponent.
    white_quantile: 1.0
    format: png8
    seed: 7
calibrate:
  photos: photograph
  chart: ohta
  # The photographs are sRGB-encoded PNGs, as their files declare: the calibration takes
  # that curve rather than fitting one to the six greys, whose fit is the study's largest
  # colour error (chart ΔE00 3.4 instead of 1.1 on this scene; issue 14).
  response: {given: srgb}
  # A fine basis with cross-validated smoothness, not the PCA prior of the other cameras:
  # with the photographed camera's family left out (calibration_accuracy), the prior meets
  # the targets on 8 of 40 cameras and its residuals exceed the patches' noise on all 40;
  # fine + CV meets them on 30 of 40 and fits within the noise. On these photographs: curves
  # 8.0/2.0/2.6 % (R/G/B) instead of the prior's 6.0/2.0/10.3 %, chart ΔE00 1.09 instead of
  # 1.14, and no "outside the prior" flag.
  basis: {fine: {step_nm: 10}}
  smoothness: cross_validated
  wavelengths: [400, 720, 10]
  reference_camera: ../data/cameras/rawtoaces_nikon_d5100.csv
camera: {from: calibrate}
scene:
  units: millimetres
  materials:
    table: {lambertian: {reflectance: 0.45}}
    wall: {lambertian: {reflectance: 0.7}}
    ball: {phong: {diffuse: 0.3, specular: 0.1, exponent: 60}}
    glass: {glass: {ior: {sellmeier: bk7}}}
  objects:
    - name: table
      shape: {quad: {corners: [[-700, 0, -300], [-700, 0, 900], [700, 0, 900], [700, 0, -300]]}}
      material: table
    - name: back wall
      shape: {quad: {corners: [[-700, 0, 900], [-700, 1200, 900], [700, 1200, 900], [700, 0, 900]]}}
      material: wall
    - name: side wall
      shape: {quad: {corners: [[-700, 0, -300], [-700, 1200, -300], [-700, 1200, 900], [-700, 0, 900]]}}
      material: wall
    - name: chart
      chart: {set: ohta, position: [-150, 112, 450], normal: [0, 0.15, -1], up: [0, 1, 0]}
    - name: ball
      shape: {sphere: {center: [140, 75, 300], radius: 75}}
      material: ball
    - name: glass ball
      shape: {sphere: {center: [270, 45, 420], radius: 45}}
      material: glass
  lights:
    - ies: {name: downlight, file: ../data/ies/rab_dled6r8y_recessed_downlight_axial.ies,
            position: [0, 1100, 0], aim: [0, -1, 0], rotate_deg: 0, up: [0, 1, 0],
            lamp: {blackbody: 2856}, scale: 1}
  view:
    position: [0, 320, -300]
    look_at: [40, 90, 360]
    up: [0, 1, 0]
    focal_length_mm: 35
    film_mm: 36
    lens: {f_number: 8, focus_distance: 700}
render:
  resolution: [240, 160]
  spp: 64
  max_depth: 6
  rr_depth: 4
  seed: 0
  spectral: {bins: {count: 16, lo_nm: 400, hi_nm: 700}}
  strategy: mis
compare:
  photo: photograph
  response: calibrate
  exposure: {fit_over: table}
  regions:
    - {object: ball}
    - {object: table}
    - {object: glass ball}
  metrics: [relative_mse, smape, rmse, mean_ratio, delta_e2000, ssim]
  lamp: A                 # the camera-to-XYZ matrix of ΔE00 under CIE A (the lamp is 2856 K)
sweep:
  scene.materials.ball.phong.exponent: {from: 30, to: 1000, steps: 9, scale: log}
fit: {parameter: scene.materials.ball.phong.exponent, metric: compare.ball.relative_mse}
