version: 1
report:
  include: figure.png
