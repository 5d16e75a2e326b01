version: 1
sweep:
  description: {from: 1, to: 2, steps: 1000}
  version: {from: 1, to: 2, steps: 1000}
