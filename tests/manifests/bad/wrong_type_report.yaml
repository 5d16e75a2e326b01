version: 1
report: [a, b]
