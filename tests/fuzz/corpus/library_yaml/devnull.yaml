format: aldmp-library/1
entries:
  - {primitive: p.yaml, query: [0x10, 1e5]}
  - {primitive: /dev/null, query: [1, 2]}
