primitives: [a.yaml]
rate: 1e308
