version: 1
report:
  titel: typo
