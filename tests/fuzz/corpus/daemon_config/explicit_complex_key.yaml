primitives: [a.yaml]
? [complex, key]
: 1
