version: 1
spectra:
  lamp: {csv: {file: no_such_lamp.csv, column: emission, outside: zero}}
