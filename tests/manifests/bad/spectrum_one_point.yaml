version: 1
spectra:
  lamp: {inline: {points: [[550, 1.0]], outside: zero}}
