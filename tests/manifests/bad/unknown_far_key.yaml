version: 1
zzzz: 3
