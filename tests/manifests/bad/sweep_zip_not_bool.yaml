version: 1
sweep:
  zip: sometimes
  description: [a, b]
