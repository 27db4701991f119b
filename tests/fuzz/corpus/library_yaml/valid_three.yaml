format: aldmp-library/1
entries:
  - {primitive: p.yaml, query: [0.1, 0.2]}
  - {primitive: p.yaml, query: [0.3, 0.1]}
  - {primitive: p.yaml, query: [0.2, 0.4]}
