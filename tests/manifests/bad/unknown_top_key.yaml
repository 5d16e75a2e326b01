version: 1
reprot:
  title: typo
