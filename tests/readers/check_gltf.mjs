// Validates a glTF/GLB file with the Khronos glTF validator; fails on any error.
import { readFile } from "node:fs/promises";
import { createRequire } from "node:module";

const [modules, path] = process.argv.slice(2);
const require = createRequire(modules + "/");
const validator = require("gltf-validator");
const data = new Uint8Array(await readFile(path));
const report = await validator.validateBytes(data);
const issues = report.issues;
for (const m of issues.messages) {
  console.log(`${["error", "warning", "info", "hint"][m.severity]} ${m.code} ${m.pointer ?? ""}: ${m.message}`);
}
console.log(`gltf-validator ${report.validatorVersion}: ${issues.numErrors} errors, ${issues.numWarnings} warnings`);
process.exit(issues.numErrors === 0 ? 0 : 1);
