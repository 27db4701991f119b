primitives: [a.yaml, folder/]
