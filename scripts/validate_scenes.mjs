// Checks glTF files with the Khronos glTF-Validator and fails when any has an error.
//
// Needs Node.js (18 or newer) and the validator's npm package, looked up from the current
// directory first and then from this script's directory, so it can live outside the repo:
//
//     cd some-scratch-dir && npm install gltf-validator
//     node <repo>/scripts/validate_scenes.mjs                 # every .gltf/.glb in <repo>/scenes
//     node <repo>/scripts/validate_scenes.mjs a.gltf b.glb    # the files named
//
// Prints, per file, the issue counts by severity, every error and warning, the infos'
// codes, and the triangle/vertex totals the validator computed. Exit status 1 when a file
// has an error or cannot be read.

import { createRequire } from "node:module";
import { readFile, readdir } from "node:fs/promises";
import path from "node:path";
import { fileURLToPath } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));

function loadValidator() {
  for (const base of [process.cwd(), here]) {
    try {
      return createRequire(path.join(base, "noop.js"))("gltf-validator");
    } catch {
      // Not installed under this base; try the next one.
    }
  }
  console.error("gltf-validator not found: run `npm install gltf-validator` in the current directory");
  process.exit(2);
}

async function sceneFiles() {
  const dir = path.join(here, "..", "scenes");
  const names = (await readdir(dir)).filter((n) => n.endsWith(".gltf") || n.endsWith(".glb"));
  return names.sort().map((n) => path.join(dir, n));
}

const SEVERITY = ["error", "warning", "info", "hint"];

async function check(validator, file) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0, // 0 = unlimited
    // External buffers resolve next to the file, as glTF relative URIs do.
    externalResourceFunction: (uri) => readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))),
  });
  const counts = report.issues;
  const info = report.info ?? {};
  console.log(
    `${path.basename(file)}: ${counts.numErrors} errors, ${counts.numWarnings} warnings, ` +
      `${counts.numInfos} infos, ${counts.numHints} hints; ` +
      `${info.totalTriangleCount ?? "?"} triangles, ${info.totalVertexCount ?? "?"} vertices, ` +
      `${info.drawCallCount ?? "?"} draw calls`,
  );
  for (const m of counts.messages) {
    const severity = SEVERITY[m.severity] ?? String(m.severity);
    if (m.severity <= 1) {
      console.log(`  ${severity} ${m.code} at ${m.pointer ?? m.offset ?? "?"}: ${m.message}`);
    } else {
      console.log(`  ${severity} ${m.code}: ${m.message}`);
    }
  }
  return counts.numErrors === 0;
}

const validator = loadValidator();
const files = process.argv.length > 2 ? process.argv.slice(2) : await sceneFiles();
let ok = true;
for (const file of files) {
  try {
    ok = (await check(validator, file)) && ok;
  } catch (err) {
    console.log(`${file}: cannot validate: ${err}`);
    ok = false;
  }
}
process.exit(ok ? 0 : 1);
