# redocly lint's recommended rules, strict: every warning is an error (scripts/check-api.sh).
extends:
  - recommended-strict
rules:
  # The project has not chosen a licence yet (noted for the maintainers); the description says none.
  info-license: off
