version: 1
sweep:
  description: [a, b
