version: 1
report: {}
sweep:
  zip: true
  description: [a, b, c]
  report.title: [x, y]
