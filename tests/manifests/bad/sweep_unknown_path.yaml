version: 1
sweep:
  descripton: [a, b]
