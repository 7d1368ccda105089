// Writes a copy of a glTF model whose images are re-encoded by an encoder bounce shares no
// code with, for the image-codec tests. Used by scripts/make_compressed_fixtures.sh:
//
//     node image_fixture.mjs IN.glb OUT.glb etc1s|uastc|webp [BASISU]
//
// - etc1s, uastc: KTX2 files with Basis Universal data (KHR_texture_basisu, required, no PNG
//   fallback), each encoded from the original image by Binomial's `basisu` command-line tool
//   (path BASISU). UASTC files are Zstandard-supercompressed (basisu's default for KTX2),
//   ETC1S ones BasisLZ.
// - webp: lossy WebP at quality 80 (EXT_texture_webp, required, no fallback) by Google's
//   libwebp, through sharp. The image's embedded ICC profile is ignored, as glTF 2.0 says
//   every colour-space chunk of a PNG or JPEG must be (sharp would otherwise convert the
//   texels by it, and so would not encode the texels a glTF viewer reads).
//
// Needs @gltf-transform/core, @gltf-transform/extensions and, for webp, sharp, looked up
// from the current directory.

import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import path from "node:path";

const require = createRequire(path.join(process.cwd(), "noop.js"));
const { NodeIO } = require("@gltf-transform/core");
const { EXTTextureWebP, KHRTextureBasisu } = require("@gltf-transform/extensions");

const [input, output, mode, basisu] = process.argv.slice(2);
if (!["etc1s", "uastc", "webp"].includes(mode) || (mode !== "webp" && !basisu)) {
  console.error("usage: node image_fixture.mjs IN.glb OUT.glb etc1s|uastc|webp [BASISU]");
  process.exit(2);
}

// The image `png` as KTX2 with Basis Universal data in `mode`.
function basisEncode(png, scratch, i) {
  const pngPath = path.join(scratch, `image${i}.png`);
  const ktx2Path = path.join(scratch, `image${i}.ktx2`);
  writeFileSync(pngPath, png);
  const flags = mode === "uastc" ? ["-uastc"] : [];
  execFileSync(basisu, ["-ktx2", ...flags, "-file", pngPath, "-output_file", ktx2Path], {
    stdio: "ignore",
  });
  return readFileSync(ktx2Path);
}

// The image `png` as lossy WebP, its stored texels taken as they are.
async function webpEncode(png) {
  const sharp = require("sharp");
  return sharp(png, { ignoreIcc: true }).webp({ quality: 80 }).toBuffer();
}

const io = new NodeIO().registerExtensions([EXTTextureWebP, KHRTextureBasisu]);
const document = await io.read(input);
const extension = mode === "webp" ? EXTTextureWebP : KHRTextureBasisu;
document.createExtension(extension).setRequired(true);
const scratch = mkdtempSync(path.join(tmpdir(), "image-fixture-"));
try {
  for (const [i, texture] of document.getRoot().listTextures().entries()) {
    if (mode === "webp") {
      texture.setImage(await webpEncode(texture.getImage())).setMimeType("image/webp");
    } else {
      texture.setImage(basisEncode(texture.getImage(), scratch, i)).setMimeType("image/ktx2");
    }
  }
} finally {
  rmSync(scratch, { recursive: true, force: true });
}
await io.write(output, document);
