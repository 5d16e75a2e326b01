description: no version
