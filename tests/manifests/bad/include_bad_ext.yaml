version: 1
report:
  include: [notes.txt]
