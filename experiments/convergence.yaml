version: 1
report:
  title: "Convergence: error against samples and time, one factor at a time"
description: >
  How fast does each renderer setting converge, and to what? The Cornell box and the study's
  tabletop scene (photo_match.yaml, seen through the Nikon D5100's measured sensitivities
  instead of the calibrated ones) rendered progressively at 1, 2, 4, … 256 samples per
  pixel; the relative MSE of camera RGB against a hero-wavelength reference at 4,096
  samples per pixel (its own noise subtracted), for a baseline (16 bins over 400–700 nm,
  Sobol points, MIS, depth 8 with Russian roulette from 5) and the baseline with one factor
  changed: 9 or 32 bins or hero wavelengths; independent samples; BSDF sampling only (no
  next-event estimation) or light sampling only; depth 1, 2, 4, or unlimited (a cap of 1000
  that Russian roulette never reaches). Each curve's fitted relMSE(n) = B + V/n separates a
  representation's bias floor B from its variance V. Small images and 256 samples keep the
  study to a couple of minutes in `make run`; raise max_spp (and the reference, ≥ 16×) for
  the full range.
convergence:
  scenes:
    - {manifest: cornell_box.yaml, resolution: [32, 32]}
    - {manifest: photo_match.yaml, resolution: [36, 24], camera: ../data/cameras/rawtoaces_nikon_d5100.csv}
  max_spp: 256
  seed: 0
  baseline: {spectral: {bins: {count: 16, lo_nm: 400, hi_nm: 700}}, sampler: sobol, strategy: mis, max_depth: 8, rr_depth: 5}
  reference: {spp: 4096, spectral: {hero: visible}, max_depth: 1000}
  vary:
    spectral:
      - {bins: {count: 9, lo_nm: 400, hi_nm: 700}}
      - {bins: {count: 32, lo_nm: 400, hi_nm: 700}}
      - {hero: visible}
    sampler: [independent]
    strategy: [bsdf, light]
    max_depth: [1, 2, 4, 1000]
