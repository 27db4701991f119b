primitives: [a.yaml]
rate: fast
