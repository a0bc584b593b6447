// Validates .glb files with the Khronos glTF validator.
// Usage: node validate.mjs FILE.glb [...]  → one JSON line per file:
//   {"file", "errors", "warnings", "infos", "messages": [{code, severity, message, pointer}]}
// Exit status 0 when every file has zero errors, 1 otherwise, 2 on usage errors.
import { readFile } from 'node:fs/promises';
import validator from 'gltf-validator';

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: node validate.mjs FILE.glb [...]');
  process.exit(2);
}
let failed = false;
for (const file of files) {
  const data = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(data, { maxIssues: 200, writeTimestamp: false });
  const i = report.issues;
  const out = {
    file,
    errors: i.numErrors,
    warnings: i.numWarnings,
    infos: i.numInfos,
    messages: i.messages.map((m) => ({ code: m.code, severity: m.severity, message: m.message, pointer: m.pointer })),
  };
  if (i.numErrors > 0) failed = true;
  console.log(JSON.stringify(out));
}
process.exit(failed ? 1 : 0);
