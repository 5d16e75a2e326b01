version: 3
report:
  include: [a.png, b.svg, c.exe]
sweep:
  description: []
