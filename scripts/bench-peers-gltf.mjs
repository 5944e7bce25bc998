// Measures a glTF animation of a capture's markers as three.js plays it,
// whoever wrote the file (Mokey, glTF-Transform, gltfpack): at every source
// frame, each node named as a marker against the source's sample (the
// source as `mokey convert` writes it to TRC, gaps kept), the frame's mean
// distance, then the mean over frames (mm), as Mokey measures. Also the
// keys: each channel's key count, their mean over the channels, and the
// file's bytes.
//
//   node scripts/bench-peers-gltf.mjs FILE.glb SOURCE.trc METRES_PER_UNIT TURNED(0|1)
//
// Prints one JSON object. Nodes are found by name, not index: a peer may
// reorder them.
import { readFileSync, statSync } from 'node:fs';

globalThis.ProgressEvent ??= class ProgressEvent extends Event {
  constructor(type, init = {}) {
    super(type);
    Object.assign(this, init);
  }
};
const tools = process.env.GLTF_PEERS;
const THREE = await import(tools + '/node_modules/three/build/three.module.js');
const { GLTFLoader } = await import(tools + '/node_modules/three/examples/jsm/loaders/GLTFLoader.js');
// gltfpack -c's files (EXT_meshopt_compression): three.js's own decoder.
const { MeshoptDecoder } = await import(tools + '/node_modules/three/examples/jsm/libs/meshopt_decoder.module.js');
await MeshoptDecoder.ready;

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
  return { names, rate: Number(header.DataRate), rows };
}

const [file, sourcePath, metresArg, turnedArg] = process.argv.slice(2);
const k = Number(metresArg);
const turn = turnedArg === '1';
const bytes = readFileSync(file);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const loader = new GLTFLoader().setMeshoptDecoder(MeshoptDecoder);
const gltf = await new Promise((ok, bad) => loader.parse(buffer, '', ok, bad));
const source = readTrc(sourcePath);
const json = gltf.parser.json;
// Keys per channel: the input accessor's count of each channel's sampler.
const counts = [];
for (const a of json.animations ?? []) {
  for (const c of a.channels) counts.push(json.accessors[a.samplers[c.sampler].input].count);
}
const byName = new Map();
gltf.scene.traverse((o) => {
  if (o.name) byName.set(o.name, o);
});
// three.js sanitises node names for its property bindings; a marker named
// with dots or spaces is found by that name too.
const nodeOf = (name) =>
  byName.get(name) ?? byName.get(THREE.PropertyBinding.sanitizeNodeName(name)) ?? null;
const nodes = source.names.map(nodeOf);
const missing = source.names.filter((_, m) => nodes[m] === null);
const mixer = new THREE.AnimationMixer(gltf.scene);
const actions = gltf.animations.map((clip) => {
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  return action;
});
const toGltf = ([x, y, z]) => (turn ? [x * k, z * k, -y * k] : [x * k, y * k, z * k]);
const position = new THREE.Vector3();
let sum = 0;
let measured = 0;
for (let f = 0; f < source.rows.length; f++) {
  for (const action of actions) action.reset();
  mixer.setTime(Math.fround(f / source.rate));
  gltf.scene.updateMatrixWorld(true);
  let frameSum = 0;
  let count = 0;
  source.rows[f].forEach((p, m) => {
    if (p === null || nodes[m] === null) return;
    nodes[m].getWorldPosition(position);
    const s = toGltf(p);
    frameSum += Math.hypot(position.x - s[0], position.y - s[1], position.z - s[2]);
    count++;
  });
  if (count > 0) {
    sum += (frameSum / count) * 1000;
    measured++;
  }
}
console.log(
  JSON.stringify({
    file,
    bytes: statSync(file).size,
    channels: counts.length,
    keys: counts.reduce((a, b) => a + b, 0),
    keys_per_channel: counts.length ? counts.reduce((a, b) => a + b, 0) / counts.length : 0,
    mean_error_mm: sum / Math.max(measured, 1),
    markers_not_found: missing.length,
  }),
);
