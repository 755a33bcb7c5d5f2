# openapi-python-client's settings for the generated-client check (tests/contract/generated.sh).
# The policy map is an SVG document: read it as text.
content_type_overrides:
  image/svg+xml: text/plain
