version: 1
report:
  title: "Calibration accuracy: every camera left out in turn, by noise, basis and lamps"
description: >
  How well does one ColorChecker photograph recover a camera? Every camera in data/cameras is
  recovered in turn from simulated chart values (exact spectral integration, Gaussian noise
  with σ a fraction of the largest patch value), left out of the PCA prior it is tested
  against, for 9 boxes (the notes' baseline), 8 Gaussians, a fine 10 nm basis with
  cross-validated smoothness, the prior (mean + 2 components) and the prior plus a smooth
  10 nm residual of cross-validated weight, from one photo under A
  or one under A plus one under D65. Errors: curve relative RMSE per channel (after a
  per-channel scale), mean relative RGB error and ΔE00 (after fitted camera-to-XYZ
  matrices) of the chart under D65. Physics notes §5.3.
spectra:
  A: {cie: A}
  D65: {cie: D65}
calibration_accuracy:
  cameras: ../data/cameras
  chart: ohta
  noise: [0, 0.005, 0.02]
  bases: [{boxes: {n: 9}}, {gaussian: {n: 8}}, {fine: {step_nm: 10}}, {prior: {components: 2}}, {prior_residual: {components: 2, step_nm: 10}}]
  lamp_sets: [[A], [A, D65]]
  evaluate: D65
  wavelengths: [400, 720, 10]
  # The evaluations that do not flatter (issue 14): each camera photographed (8-bit sRGB,
  # perspective, 0.5% shot noise) under A and D65 and calibrated, with its family (same
  # maker, or curves within 5%) left out of the prior; and six synthetic cameras unlike any
  # measured one (layered sensor, phone, machine vision with an IR tail, peaks ±20 nm,
  # secondary lobes). Each is fitted on the solve grid and again on 380–780 nm (where the
  # tables of A, D65 and the cameras end), curve errors over 400–720 nm either way: a camera
  # with light beyond the grid cannot be recovered on it (calibrate::accuracy).
  photographed:
    noise: 0.005
    lamps: [A, D65]
    wider_grids: [[380, 780, 10]]
