// The Khronos glTF Validator on GLB files: node validate.mjs FILE.glb... ; prints one JSON line
// per file ({file, errors, warnings, infos, messages: the first 20}) and exits 1 when any file
// has an error. NODE_PATH: where gltf-validator is installed.
import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";
const require = createRequire(process.env.NODE_PATH ? path.resolve(process.env.NODE_PATH) + "/" : import.meta.url);
const validator = require("gltf-validator");

let failed = false;
for (const file of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), { maxIssues: 200 });
  const issues = report.issues;
  const out = { file, errors: issues.numErrors, warnings: issues.numWarnings, infos: issues.numInfos,
                messages: issues.messages.slice(0, 20).map(m => `${m.severity} ${m.code} ${m.pointer || ""}: ${m.message}`) };
  console.log(JSON.stringify(out));
  if (issues.numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
