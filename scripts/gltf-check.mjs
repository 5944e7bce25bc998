// Plays Mokey's glTF exports back with tools nobody here wrote: the Khronos
// glTF-Validator must report no error, and three.js (GLTFLoader and
// AnimationMixer, its own LINEAR and CUBICSPLINE interpolants) must give, at every source
// frame, positions whose error against the source equals the
// mean_error_mm that `mokey export --json` reported.
//
//   node scripts/gltf-check.mjs MANIFEST.json
//
// MANIFEST: [{"glb": PATH, "report": PATH (export --json), "source": PATH
// (the source as a TRC, from `mokey convert`)}]. Prints one line per asset;
// exits 1 if any check fails.
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
const require = createRequire(process.env.GLTF_TOOLS + '/');
const validator = require('gltf-validator');
// three.js reads a .gltf's data-URI buffer through fetch and reports
// progress with the browser's ProgressEvent, which Node lacks.
globalThis.ProgressEvent ??= class ProgressEvent extends Event {
  constructor(type, init = {}) {
    super(type);
    Object.assign(this, init);
  }
};
const THREE = await import(process.env.GLTF_TOOLS + '/node_modules/three/build/three.module.js');
const { GLTFLoader } = await import(process.env.GLTF_TOOLS + '/node_modules/three/examples/jsm/loaders/GLTFLoader.js');
// EXT_meshopt_compression (export --compress): three.js's own decoder.
const { MeshoptDecoder } = await import(process.env.GLTF_TOOLS + '/node_modules/three/examples/jsm/libs/meshopt_decoder.module.js');
await MeshoptDecoder.ready;

/** A TRC as Mokey's writer writes it: names, units, rate, rows (null where a sample is missing). */
function readTrc(path) {
  const lines = readFileSync(path, 'utf8').split(/\r?\n/);
  const keys = lines[1].split('\t');
  const values = lines[2].split('\t');
  const header = Object.fromEntries(keys.map((k, i) => [k, values[i]]));
  const names = lines[3].split('\t').slice(2).filter((n) => n !== '');
  const rows = [];
  for (const line of lines.slice(5)) {
    if (line.trim() === '') continue;
    const f = line.split('\t');
    const row = [];
    for (let m = 0; m < names.length; m++) {
      const xyz = f.slice(2 + 3 * m, 5 + 3 * m);
      row.push(xyz.length === 3 && xyz.every((v) => v !== '' && Number.isFinite(Number(v))) ? xyz.map(Number) : null);
    }
    rows.push(row);
  }
  return { names, rate: Number(header.DataRate), units: header.Units, rows };
}

let failed = 0;
for (const c of JSON.parse(readFileSync(process.argv[2], 'utf8'))) {
  const bytes = readFileSync(c.glb);
  const report = JSON.parse(readFileSync(c.report, 'utf8'));
  const result = await validator.validateBytes(new Uint8Array(bytes));
  const errors = result.issues.numErrors;
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  const loader = new GLTFLoader().setMeshoptDecoder(MeshoptDecoder);
  const gltf = await new Promise((ok, bad) => loader.parse(buffer, '', ok, bad));
  // A compressed export must really be compressed, and a plain one plain.
  const required = gltf.parser.json.extensionsRequired ?? [];
  const compressed = required.includes('EXT_meshopt_compression');
  const asked = (report.gltf?.compression ?? null) === 'EXT_meshopt_compression';
  const extras = gltf.asset.extras.mokey;
  const nodes = await gltf.parser.getDependencies('node');
  const source = readTrc(c.source);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const actions = [];
  for (const clip of gltf.animations) {
    const action = mixer.clipAction(clip);
    actions.push(action);
    action.setLoop(THREE.LoopOnce, 1);
    action.clampWhenFinished = true;
    action.play();
  }
  // Measured: the nodes Mokey draws (a marker with keys, every joint).
  const drawn = gltf.parser.json.nodes.map((n) => n.mesh !== undefined);
  const k = extras.metres_per_source_unit;
  const turn = extras.turned_from_z_up;
  const toGltf = ([x, y, z]) => (turn ? [x * k, z * k, -y * k] : [x * k, y * k, z * k]);
  const position = new THREE.Vector3();
  let sum = 0;
  let measuredFrames = 0;
  for (let f = 0; f < source.rows.length; f++) {
    // The time as Mokey wrote it (f32). A finished LoopOnce action stays
    // paused, so each frame starts it afresh; past its last key it holds
    // the last value, as glTF says.
    for (const action of actions) action.reset();
    mixer.setTime(Math.fround(f / source.rate));
    gltf.scene.updateMatrixWorld(true);
    let frameSum = 0;
    let count = 0;
    source.rows[f].forEach((p, m) => {
      const node = nodes[m];
      if (p === null || !drawn[m]) return;
      node.getWorldPosition(position);
      const s = toGltf(p);
      frameSum += Math.hypot(position.x - s[0], position.y - s[1], position.z - s[2]);
      count++;
    });
    if (count > 0) {
      // The frame's mean distance, metres to mm.
      sum += (frameSum / count) * 1000;
      measuredFrames++;
    }
  }
  const threeMean = sum / measuredFrames;
  const mokeyMean = report.mean_error_mm;
  const gap = Math.abs(threeMean - mokeyMean);
  const ok = errors === 0 && compressed === asked && gap <= 0.01 + 1e-5 * Math.max(1, mokeyMean);
  if (!ok) failed++;
  console.log(
    `${ok ? 'ok  ' : 'FAIL'} ${c.glb}: validator ${errors} errors, ${result.issues.numWarnings} warnings; ` +
      `${compressed ? 'meshopt, ' : ''}three.js mean ${threeMean.toFixed(4)} mm, mokey ${mokeyMean.toFixed(4)} mm (gap ${gap.toExponential(2)})`,
  );
  if (errors > 0) console.log(JSON.stringify(result.issues.messages.slice(0, 5)));
}
process.exit(failed > 0 ? 1 : 0);
