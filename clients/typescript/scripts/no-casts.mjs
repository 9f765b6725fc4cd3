// Fails on any type assertion in src/: `x as T`, `<T>x` or a non-null `x!`. The example must
// type-check from the generated types alone; `as const` is not an assertion of a type and is
// allowed.
import { readFileSync, readdirSync } from "node:fs";
import ts from "typescript";

const found = [];
for (const name of readdirSync("src").filter((f) => f.endsWith(".ts") && !f.endsWith(".d.ts"))) {
  const path = `src/${name}`;
  const source = ts.createSourceFile(path, readFileSync(path, "utf8"), ts.ScriptTarget.Latest, true);
  const visit = (node) => {
    const isConst = ts.isAsExpression(node) && node.type.getText(source) === "const";
    if ((ts.isAsExpression(node) && !isConst) || ts.isTypeAssertionExpression(node) || ts.isNonNullExpression(node)) {
      const { line } = source.getLineAndCharacterOfPosition(node.getStart(source));
      found.push(`${path}:${line + 1}: ${node.getText(source)}`);
    }
    ts.forEachChild(node, visit);
  };
  visit(source);
}
if (found.length > 0) {
  console.error(`type assertions in the example (the generated types should make them needless):\n${found.join("\n")}`);
  process.exit(1);
}
console.log("no type assertions in src/");
