map:
  projection:
    kind: utm[2J
  rster: {}
