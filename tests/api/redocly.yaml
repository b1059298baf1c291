# redocly lint's recommended rules, all of them, warnings failing the check (scripts/check-api.sh).
extends:
  - recommended
rules:
  # The project has not chosen a licence yet (noted for the maintainers); the description says none.
  info-license: off
