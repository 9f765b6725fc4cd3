# Problems `redocly lint` reports that are true of the service, so not fixed in the document:
# the dashboard page and the two probes are open (no token, no rate limit, no body), and answer
# no 4xx at all; documenting one would describe an answer the service never gives.
../../../openapi/openapi.json:
  operation-4xx-response:
    - '#/paths/~1/get/responses'
    - '#/paths/~1healthz/get/responses'
    - '#/paths/~1readyz/get/responses'
