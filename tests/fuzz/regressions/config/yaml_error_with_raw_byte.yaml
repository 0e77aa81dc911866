map:
  osm:
    feature_tags: ["a\"]
