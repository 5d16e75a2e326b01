version: 1
sweep:
  sweep.zip: [true, false]
