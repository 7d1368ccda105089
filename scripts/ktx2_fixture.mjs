// Writes a copy of a glTF model whose images are KTX2 files with Basis Universal data
// (KHR_texture_basisu, required, no PNG fallback), each encoded from the original image by
// Binomial's `basisu` command-line tool, for the KHR_texture_basisu tests. Used by
// scripts/make_compressed_fixtures.sh:
//
//     node ktx2_fixture.mjs IN.glb OUT.glb BASISU etc1s|uastc
//
// UASTC files are Zstandard-supercompressed (basisu's default for KTX2), ETC1S ones BasisLZ.
// Needs @gltf-transform/core and @gltf-transform/extensions, looked up from the current
// directory.

import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import path from "node:path";

const require = createRequire(path.join(process.cwd(), "noop.js"));
const { NodeIO } = require("@gltf-transform/core");
const { KHRTextureBasisu } = require("@gltf-transform/extensions");

const [input, output, basisu, mode] = process.argv.slice(2);
if (!basisu || !["etc1s", "uastc"].includes(mode)) {
  console.error("usage: node ktx2_fixture.mjs IN.glb OUT.glb BASISU etc1s|uastc");
  process.exit(2);
}
const io = new NodeIO().registerExtensions([KHRTextureBasisu]);
const document = await io.read(input);
document.createExtension(KHRTextureBasisu).setRequired(true);
const scratch = mkdtempSync(path.join(tmpdir(), "ktx2-"));
try {
  for (const [i, texture] of document.getRoot().listTextures().entries()) {
    const png = path.join(scratch, `image${i}.png`);
    const ktx2 = path.join(scratch, `image${i}.ktx2`);
    writeFileSync(png, texture.getImage());
    const flags = mode === "uastc" ? ["-uastc"] : [];
    execFileSync(basisu, ["-ktx2", ...flags, "-file", png, "-output_file", ktx2], {
      stdio: "ignore",
    });
    texture.setImage(readFileSync(ktx2)).setMimeType("image/ktx2");
  }
} finally {
  rmSync(scratch, { recursive: true, force: true });
}
await io.write(output, document);
