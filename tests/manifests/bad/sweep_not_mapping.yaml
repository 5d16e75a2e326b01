version: 1
sweep: [description]
