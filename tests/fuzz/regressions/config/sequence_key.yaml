map:
  ? [a, b]
  : 1
