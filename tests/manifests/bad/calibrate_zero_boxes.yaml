version: 1
spectra:
  A: {cie: A}
photograph:
  camera: ../../../data/cameras/rawtoaces_nikon_d5100.csv
  lamps: [A]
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
  basis: {boxes: {n: 0}}
