version: 1
description: d
sweep:
  description.text: [a, b]
