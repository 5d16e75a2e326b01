version: 1
spectra:
  white: {inline: {points: [[400, 0.8], [700, 0.8]], outside: hold}}
  bulb: {inline: {points: [[400, 1.0], [700, 1.0]], outside: zero}}
camera: {csv: {file: ../../../data/cameras/rawtoaces_nikon_d810.csv}}
scene:
  units: metres
  materials:
    white: {lambertian: {reflectance: white}}
  objects:
    - {shape: {sphere: {center: [0, 0, 0], radius: 1}}, material: white}
  point_lights:
    - {name: lamp, position: [0, 2, 0], intensity: {spectrum: blub, scale: 0.5}}
  view: {position: [0, 0, -5], look_at: [0, 0, 0], up: [0, 1, 0], fov_deg: 40}
render: {resolution: [8, 8], spp: 1, spectral: {bins: {count: 9, lo_nm: 380, hi_nm: 780}}}
