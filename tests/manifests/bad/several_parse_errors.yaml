version: one
reprot:
  title: x
  more:
    - 1
report:
  titel: y
  include: 3
description: [a]
sweep: {zip: maybe}
