primitives: {a: 1}
