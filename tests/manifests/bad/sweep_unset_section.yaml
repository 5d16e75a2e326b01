version: 1
sweep:
  report.title: [a, b]
