version: 1
sweep:
  description: {from: 1, to: 10, steps: 3, scale: logarithmic}
