primitives: [a.yaml]
rat: 1000
