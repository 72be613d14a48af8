// Babylon.js (NullEngine, no GPU) loads a GLB as a real client does and reports what its MSFT_lod
// extension loaded: node babylon_lods.mjs FILE.glb ; prints one JSON line {file, lods: the LOD
// indices onNodeLODsLoadedObservable reported, in order, meshes: names of the meshes enabled
// at the end, skeletons, error}. NODE_PATH: where @babylonjs/core and @babylonjs/loaders are.
import fs from "node:fs";
import path from "node:path";
import { pathToFileURL } from "node:url";

const root = process.env.NODE_PATH || path.join(process.cwd(), "node_modules");
const core = await import(pathToFileURL(path.join(root, "@babylonjs/core/index.js")).href);
await import(pathToFileURL(path.join(root, "@babylonjs/loaders/glTF/index.js")).href);

const file = process.argv[2];
const out = { file, lods: [], meshes: [], skeletons: 0, error: null };
try {
  const engine = new core.NullEngine();
  const scene = new core.Scene(engine);
  core.SceneLoader.OnPluginActivatedObservable.add((loader) => {
    if (loader.name !== "gltf") return;
    loader.onExtensionLoadedObservable.add((ext) => {
      if (ext.name === "MSFT_lod") ext.onNodeLODsLoadedObservable.add((i) => out.lods.push(i));
    });
  });
  const data = new Uint8Array(fs.readFileSync(file));
  const result = await core.SceneLoader.ImportMeshAsync("", "", data, scene, null, ".glb");
  await new Promise((resolve) => setTimeout(resolve, 200));  // the later LODs load after the first
  out.meshes = scene.meshes.filter((m) => m.isEnabled() && m.getTotalVertices() > 0).map((m) => m.name).sort();
  out.skeletons = result.skeletons.length;
} catch (e) {
  out.error = String(e && e.stack || e);
}
console.log(JSON.stringify(out));
process.exit(out.error ? 1 : 0);
