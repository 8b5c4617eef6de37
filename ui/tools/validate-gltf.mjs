// Validate GLB files with the Khronos glTF validator: prints one JSON report per file
// (error / warning counts and the error messages); exit status 1 when a file has errors.
// Used by tests/app/test_gltf_validator.py on the service's exports.
import { readFileSync } from "node:fs";
import validator from "gltf-validator";

let failed = false;
for (const path of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(path)), { maxIssues: 50 });
  const issues = report.issues;
  const errors = issues.messages.filter((m) => m.severity === 0).map((m) => `${m.code} ${m.pointer || ""}: ${m.message}`);
  console.log(JSON.stringify({ path, errors: issues.numErrors, warnings: issues.numWarnings, messages: errors, animations: report.info && report.info.animationCount }));
  if (issues.numErrors) failed = true;
}
process.exit(failed ? 1 : 0);
