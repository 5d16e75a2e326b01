version: 1
report: {}
sweep:
  description: {from: 0, to: 100, steps: 3, scale: log}
