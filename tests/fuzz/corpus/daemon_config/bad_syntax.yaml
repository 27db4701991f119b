primitives: [a.yaml
rate: 1000
