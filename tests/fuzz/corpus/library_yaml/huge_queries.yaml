format: aldmp-library/1
entries:
  - {primitive: p.yaml, query: [1e308]}
  - {primitive: p.yaml, query: [-1e308]}
