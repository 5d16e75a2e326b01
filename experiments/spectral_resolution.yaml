version: 1
report:
  title: "Spectral resolution: colour error and cost of box bins and hero wavelengths"
description: >
  How many box bins does spectral transport need? Mean and max CIEDE2000 of the 24
  ColorChecker Classic patches (N. Ohta) rendered with N box bins against exact integration,
  under CIE illuminant A (closed form) and D65, for bins over 380–780 nm and 400–700 nm,
  with the measured cost of carrying N bins along a path, and the per-pixel noise of 4 hero
  wavelengths with the visible pdf against paths per pixel (physics notes §7).
spectra:
  A: cie_a_closed_form
  D65: {cie: D65}
spectral_resolution:
  chart: ohta
  observer: cie1931_2deg
  illuminants: [A, D65]
  bins: [3, 6, 9, 16, 32, 81]
  ranges: [[380, 780], [400, 700]]
  hero: {spp: [1, 4, 16, 64, 256], trials: 200}
