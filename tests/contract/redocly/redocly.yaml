# Redocly's recommended rules for openapi/openapi.json, warnings as errors (scripts/contract-check
# runs `redocly lint` here and fails on any problem). The exceptions, each a fact of the service
# and not a gap in its description, are in .redocly.lint-ignore.yaml.
extends:
  - recommended-strict
