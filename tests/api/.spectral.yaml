# spectral's OpenAPI rules, all of them, warnings failing the check (scripts/check-api.sh).
extends: ["spectral:oas"]
rules:
  # No contact or licence has been chosen for the project yet; the description invents none.
  info-contact: off
