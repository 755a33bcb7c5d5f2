# The ruleset openapi.yaml is linted with (tests/contract/generated.sh): every rule of Spectral's OpenAPI
# set, as errors and warnings alike (the lint fails on either), but for the four below.
extends: [["spectral:oas", all]]
rules:
  # Every operation has a one-line summary, and a description where the summary does not say enough
  # (the WebSocket routes, sweeps); a description repeating the summary would say nothing more.
  operation-description: off
  # A self-hosted server: there is no one contact to name, the repository is the place to ask.
  info-contact: off
  # The three WebSocket routes answer a handshake with 101 Switching Protocols, which is their
  # success; asyncapi.yaml describes what follows on the connection.
  operation-success-response: off
  # Tags are listed in the order a reader meets them (system, agents, training, …), not alphabetically.
  openapi-tags-alphabetical: off
