version: 1
sweep:
  version: [1, 2]
