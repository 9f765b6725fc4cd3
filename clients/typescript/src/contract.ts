// The OpenAPI document as a run-time contract: every answer the client receives is checked
// against the schema the document gives for its route, method, status and media type (ajv, JSON
// Schema 2020-12 as OpenAPI 3.1 uses it), and example files are read into their request types
// by validating them, so no value is ever cast to a type.
import { readFileSync } from "node:fs";
import { Ajv2020, type ValidateFunction } from "ajv/dist/2020.js";
import type { Middleware } from "openapi-fetch";
import type { components } from "./schema.js";

type Schemas = components["schemas"];

const DOCUMENT = "openapi.json";

/** A JSON Schema validator loaded with the document at `path`. */
export class Contract {
  private readonly ajv: Ajv2020;
  private readonly document: { paths: Record<string, Record<string, Operation>> };
  /** How many answers were checked against their schema. */
  checked = 0;

  constructor(path: string) {
    this.document = JSON.parse(readFileSync(path, "utf8"));
    // `strict: false`: the document's own keywords (`discriminator`, `example`) are not JSON
    // Schema's; the formats utoipa writes are checked here.
    this.ajv = new Ajv2020({ strict: false, allErrors: true });
    this.ajv.addFormat("int32", {
      type: "number",
      validate: (x: number) => Number.isInteger(x) && x >= -(2 ** 31) && x < 2 ** 31,
    });
    this.ajv.addFormat("int64", { type: "number", validate: (x: number) => Number.isInteger(x) });
    this.ajv.addFormat("double", { type: "number", validate: (x: number) => Number.isFinite(x) });
    this.ajv.addSchema(this.document, DOCUMENT);
  }

  /** Reads a JSON file as the schema `name`: the file must validate against it. */
  load<N extends keyof Schemas>(name: N, file: string): Schemas[N] {
    const data: unknown = JSON.parse(readFileSync(file, "utf8"));
    const validate = this.validator<Schemas[N]>(`#/components/schemas/${name}`);
    if (validate(data)) return data;
    throw new Error(`${file} is not a ${name}: ${this.ajv.errorsText(validate.errors)}`);
  }

  /** The validator of the schema at `pointer` in the document. */
  private validator<T>(pointer: string): ValidateFunction<T> {
    return this.ajv.compile<T>({ $ref: `${DOCUMENT}${pointer}` });
  }

  /** openapi-fetch middleware: throws on any answer its route does not document. */
  middleware(): Middleware {
    return {
      onResponse: async ({ request, response, schemaPath }) => {
        const method = request.method.toLowerCase();
        const where = `${request.method} ${schemaPath} ${response.status}`;
        const documented = this.document.paths[schemaPath]?.[method]?.responses?.[response.status];
        if (documented === undefined) throw new Error(`${where}: an undocumented status`);
        const mediaType = (response.headers.get("content-type") ?? "").split(";")[0]?.trim() ?? "";
        const content = documented.content?.[mediaType];
        if (content === undefined) throw new Error(`${where}: undocumented media type ${mediaType}`);
        if (!mediaType.endsWith("json")) return undefined;
        const pointer = ["paths", schemaPath, method, "responses", String(response.status)]
          .concat(["content", mediaType, "schema"])
          .map((part) => part.replaceAll("~", "~0").replaceAll("/", "~1"))
          .join("/");
        const validate = this.validator<unknown>(`#/${pointer}`);
        const body: unknown = await response.clone().json();
        if (!validate(body)) {
          throw new Error(`${where}: the answer breaks its schema: ${this.ajv.errorsText(validate.errors)}`);
        }
        this.checked += 1;
        return undefined;
      },
    };
  }
}

interface Operation {
  responses?: Record<string, { content?: Record<string, unknown> }>;
}
