// Writes BoxTextured without its texture and with a COLOR_0 of normalised unsigned bytes, a
// function of each vertex's position, for the KHR_draco_mesh_compression test of normalised
// integer attributes (the Fox has none). Used by scripts/make_compressed_fixtures.sh, which
// compresses the result with glTF-Transform's Draco encoder:
//
//     node vertex_colour_fixture.mjs IN.glb OUT.glb
//
// Needs @gltf-transform/core, looked up from the current directory.

import { createRequire } from "node:module";
import path from "node:path";

const require = createRequire(path.join(process.cwd(), "noop.js"));
const { NodeIO } = require("@gltf-transform/core");

const [input, output] = process.argv.slice(2);
if (!output) {
  console.error("usage: node vertex_colour_fixture.mjs IN.glb OUT.glb");
  process.exit(2);
}
const io = new NodeIO();
const document = await io.read(input);
const root = document.getRoot();
for (const texture of root.listTextures()) texture.dispose();
for (const mesh of root.listMeshes()) {
  for (const primitive of mesh.listPrimitives()) {
    const position = primitive.getAttribute("POSITION");
    const colours = new Uint8Array(position.getCount() * 4);
    const p = [0, 0, 0];
    for (let i = 0; i < position.getCount(); i++) {
      position.getElement(i, p);
      // Distinct, mid-range values on each axis: a decoder that scaled the bytes again or
      // read them as floats would saturate or zero them.
      for (let axis = 0; axis < 3; axis++) colours[4 * i + axis] = Math.round(40 + 150 * (p[axis] + 0.5) + 10 * axis);
      colours[4 * i + 3] = 200;
    }
    const accessor = document
      .createAccessor("COLOR_0")
      .setType("VEC4")
      .setArray(colours)
      .setNormalized(true)
      .setBuffer(position.getBuffer());
    primitive.setAttribute("COLOR_0", accessor);
  }
}
await io.write(output, document);
