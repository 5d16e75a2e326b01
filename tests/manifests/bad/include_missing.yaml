version: 1
report:
  include: [missing.png]
