version: -1
