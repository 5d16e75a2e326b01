version: 1
description: a
description: b
