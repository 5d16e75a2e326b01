version: 1
report:
  title: "The Cornell box, rendered spectrally from its measured data"
description: >
  The Cornell box from its measured data (Cornell Program of Computer Graphics): geometry,
  the white, red and green Lambertian reflectances and the lamp's emission spectrum, seen by
  the Cornell camera (position (278, 273, -800) mm, focal length 35 mm, 25 mm film) through
  a Nikon D810's measured sensitivities. Spectral path tracing with box bins over 400-700 nm
  (the measured range), as many as the scene's own colours need: the fewest whose CIEDE2000
  error on every light the box can make (the lamp times products of up to three of its
  reflectances, since the walls light each other) is within 0.5; 16 bins miss it on the
  saturated walls. Next-event estimation and MIS, depth 8.
spectra:
  white: {csv: {file: ../data/cornell_box/reflectance_4nm.csv, column: white, outside: hold, reflectance: true}}
  red: {csv: {file: ../data/cornell_box/reflectance_4nm.csv, column: red, outside: hold, reflectance: true}}
  green: {csv: {file: ../data/cornell_box/reflectance_4nm.csv, column: green, outside: hold, reflectance: true}}
  # Relative spectral radiance (the Cornell/Mitsuba table has no absolute units).
  lamp: {csv: {file: ../data/cornell_box/light_emission.csv, column: emission, outside: zero}}
camera: {csv: {file: ../data/cameras/rawtoaces_nikon_d810.csv}}
scene:
  units: millimetres
  materials:
    white: {lambertian: {reflectance: white}}
    red: {lambertian: {reflectance: red}}
    green: {lambertian: {reflectance: green}}
  objects:
    - name: white walls
      shape: {mesh: {file: ../data/cornell_box/cornell_box.obj, objects: [floor, ceiling, back_wall]}}
      material: white
    - name: green wall
      shape: {mesh: {file: ../data/cornell_box/cornell_box.obj, objects: [right_wall]}}
      material: green
    - name: red wall
      shape: {mesh: {file: ../data/cornell_box/cornell_box.obj, objects: [left_wall]}}
      material: red
    - name: light
      shape: {mesh: {file: ../data/cornell_box/cornell_box.obj, objects: [light]}}
      material: white
      emission: {spectrum: lamp, quantity: radiance, scale: 1.0, two_sided: false}
      # The measured lamp lies in the ceiling's plane; 0.1 mm lower it cannot z-fight it.
      transform: {translate: [0, -0.1, 0]}
    - name: blocks
      shape: {mesh: {file: ../data/cornell_box/cornell_box.obj, objects: [short_block, tall_block]}}
      material: white
  view:
    position: [278, 273, -800]
    direction: [0, 0, 1]
    up: [0, 1, 0]
    focal_length_mm: 35
    film_mm: 25
render:
  resolution: [256, 256]
  spp: 256
  max_depth: 8
  rr_depth: 5
  seed: 0
  spectral: {auto: {delta_e: 0.5, bounces: 3}}
  strategy: mis
