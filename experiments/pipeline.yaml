# The pipeline on its own: no stage section yet, so only the report is planned.
# Later sections (spectra, camera, scene, render, ...) add their stages here.
version: 1
description: The photomatch pipeline skeleton; stages appear as their sections are added.
report:
  title: photomatch pipeline
