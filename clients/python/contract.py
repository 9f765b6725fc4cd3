"""The OpenAPI document as a run-time contract for a Python client: every answer is checked
against the schema the document gives for its route, method, status and media type (JSON Schema
2020-12, as OpenAPI 3.1 uses it). Hook it into the generated client's httpx client:

    contract = Contract("openapi/openapi.json")
    Client(base_url=..., httpx_args={"event_hooks": {"response": [contract.check]}})
"""

import json
import re
from pathlib import Path

import httpx
from jsonschema import Draft202012Validator
from referencing import Registry, Resource
from referencing.jsonschema import DRAFT202012

DOCUMENT = "urn:sdmc-codesign:openapi"


class Contract:
    def __init__(self, path):
        self.document = json.loads(Path(path).read_text())
        resource = Resource.from_contents(self.document, default_specification=DRAFT202012)
        self.registry = Registry().with_resource(DOCUMENT, resource)
        # `/v1/jobs/{id}` matches `/v1/jobs/0a1b...`; a literal path wins over a template.
        self.routes = sorted(
            (
                (re.compile("^" + re.sub(r"\\\{[^}]+\\\}", "[^/]+", re.escape(t)) + "$"), t)
                for t in self.document["paths"]
            ),
            key=lambda route: "{" in route[1],
        )
        self.checked = 0

    def route(self, path):
        for pattern, template in self.routes:
            if pattern.match(path):
                return template
        raise AssertionError(f"{path}: not a route of the document")

    def check(self, response: httpx.Response):
        """Raises AssertionError unless the answer is one its route documents."""
        response.read()
        request = response.request
        template = self.route(request.url.path)
        method = request.method.lower()
        where = f"{request.method} {template} {response.status_code}"
        documented = self.document["paths"][template][method]["responses"].get(str(response.status_code))
        assert documented is not None, f"{where}: an undocumented status"
        media_type = response.headers.get("content-type", "").split(";")[0].strip()
        assert media_type in documented.get("content", {}), f"{where}: undocumented media type {media_type}"
        if not media_type.endswith("json"):
            return
        pointer = "/".join(
            part.replace("~", "~0").replace("/", "~1")
            for part in ["paths", template, method, "responses", str(response.status_code), "content", media_type, "schema"]
        )
        validator = Draft202012Validator({"$ref": f"{DOCUMENT}#/{pointer}"}, registry=self.registry)
        errors = sorted(validator.iter_errors(response.json()), key=lambda e: list(e.absolute_path))
        assert not errors, f"{where}: the answer breaks its schema: " + "; ".join(
            f"{'/'.join(map(str, e.absolute_path))}: {e.message}"[:300] for e in errors[:5]
        )
        self.checked += 1
