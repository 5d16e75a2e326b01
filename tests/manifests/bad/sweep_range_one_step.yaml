version: 1
sweep:
  version: {from: 1, to: 1, steps: 1}
