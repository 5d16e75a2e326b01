version: 1
report:
  title: x
 include: []
