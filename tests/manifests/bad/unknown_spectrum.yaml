version: 1
spectra:
  A: cie_a_closed_form
spectral_resolution:
  chart: ohta
  illuminants: [A, D56]
  bins: [9]
  ranges: [[380, 780]]
