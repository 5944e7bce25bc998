#!/usr/bin/env bash
# Mokey's glTF against the glTF tools people already use (issue 29, part 4),
# on the four motions of docs/experiments/ (stand, walk, swing: markers;
# turn over: the backflip's joint tree):
#   - each take written as a full-rate glTF (Mokey, every frame a LINEAR key:
#     the markers' translations, or the joints' rotations and the root's
#     translation);
#   - glTF-Transform 4.5.1 `resample` at a ladder of tolerances (each channel
#     keeps its own key times), and gltfpack 1.3.0 at its defaults (30 Hz
#     resampling, quantisation), with `-af 0`, and with `-c` (its meshopt
#     compression, EXT_meshopt_compression);
#   - every peer file played back by three.js 0.187.0 at every source frame
#     (scripts/bench-peers-gltf.mjs), its error against the source measured
#     as Mokey measures;
#   - Mokey at the same keys per channel (pose key frames, cubic; per-channel
#     keys, linear and cubic; on the skeleton slerp for linear) and, at the
#     same file bytes, the least error of any file Mokey wrote for the motion
#     (a ladder of counts: 2, 3, 4 keys and 0.5 to 75 % of the frames, pose
#     and per-channel, linear and cubic, each also with --compress
#     (per-channel also lossless, --grid-mm 0; and on a grid of 10⁻⁴ mm),
#     per-channel also with --share-keys, and the files at the peers' keys)
#     no larger than the peer's.
# Mokey's errors are its `export --json` (the file as written; three.js plays
# Mokey's files to the same error within 0.01 mm, scripts/gltf-check.sh).
# Prints a Markdown table. npm packages go into target/tools/gltf-peers.
#
#   scripts/bench-peers-gltf.sh [stand|walk|swing|turn-over ...]
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm >/dev/null
fi
tools=target/tools/gltf-peers
if [ ! -x "$tools/node_modules/.bin/gltf-transform" ] || [ ! -x "$tools/node_modules/.bin/gltfpack" ] \
  || [ ! -d "$tools/node_modules/three" ]; then
  mkdir -p "$tools"
  npm install --silent --no-audit --no-fund --prefix "$tools" \
    @gltf-transform/cli@4.5.1 gltfpack@1.3.0 three@0.187.0
fi
cargo build --release -p mokey-cli --locked --quiet
export GLTF_PEERS="$PWD/$tools"
exec python3 - "$@" <<'PY'
import json, os, subprocess, sys

MOKEY = "target/release/mokey"
BIN = os.environ["GLTF_PEERS"] + "/node_modules/.bin"
OUT = "target/bench-peers-gltf"
MOTIONS = [
    ("stand", "tests/fixtures/bmc/static_run.trc", []),
    ("walk", "tests/fixtures/opensim-core/test_walking.trc", ["--zeros-missing"]),
    ("swing", "tests/fixtures/kineticstoolkit/kinematics_tennis_serve.c3d", []),
    ("turn-over", "tests/fixtures/mass-snu/backflip.bvh", []),
]
TOLERANCES = [1e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2]
RATES = [0.005, 0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2, 0.3, 0.5, 0.75]
only = sys.argv[1:]
os.makedirs(OUT, exist_ok=True)


def run(args):
    return subprocess.run(args, check=True, capture_output=True, text=True).stdout


def mokey_export(path, read, out, extra):
    report = json.loads(run([MOKEY, "export", path, out, "--json", *read, *extra]))
    return {
        "bytes": report["gltf"]["bytes"],
        "keys_per_channel": report["gltf"]["keys"] / max(report["gltf"]["channels"], 1),
        "mean_error_mm": report["mean_error_mm"],
    }


def played(glb, source, metres, turned):
    return json.loads(
        run(["node", "scripts/bench-peers-gltf.mjs", glb, source, str(metres), "1" if turned else "0"])
    )


rows = []
for name, path, read in MOTIONS:
    if only and name not in only:
        continue
    info = json.loads(run([MOKEY, "info", path, "--json", *read]))
    frames = info["frames"]
    # A skeleton's channels are rotations: slerp where markers are linear.
    line = "slerp" if path.endswith((".bvh", ".htr")) else "linear"
    source = f"{OUT}/{name}.source.trc"
    run([MOKEY, "convert", path, source, *read])
    full = f"{OUT}/{name}.full.glb"
    report = json.loads(
        run([MOKEY, "export", path, full, "--json", "--count", str(frames), "--algorithm", "uniform",
             "--recovery", line, *read])
    )
    # The asset's own note of its units and axes.
    with open(full, "rb") as f:
        data = f.read()
    length = int.from_bytes(data[12:16], "little")
    extras = json.loads(data[20:20 + length])["asset"]["extras"]["mokey"]
    metres, turned = extras["metres_per_source_unit"], extras["turned_from_z_up"]
    peers = []
    for t in TOLERANCES:
        out = f"{OUT}/{name}.resample-{t:g}.glb"
        run([f"{BIN}/gltf-transform", "resample", full, out, "--tolerance", str(t)])
        peers.append((f"glTF-Transform resample {t:g}", out))
    for label, flags, tag in [
        ("gltfpack defaults", [], ""),
        ("gltfpack -af 0", ["-af", "0"], "-af0"),
        ("gltfpack -c", ["-c"], "-c"),
    ]:
        out = f"{OUT}/{name}.gltfpack{tag}.glb"
        run([f"{BIN}/gltfpack", "-i", full, "-o", out, *flags])
        peers.append((label, out))
    # Mokey's ladder, for the same bytes.
    ladder = []
    counts = sorted({2, 3, 4, *(max(2, round(rate * frames)) for rate in RATES)})
    for count in counts:
        for label, extra in [
            (f"pose, {line}", ["--recovery", line]),
            ("pose, cubic", ["--recovery", "cubic"]),
            (f"per-channel, {line}", ["--per-channel", "--recovery", line]),
            ("per-channel, cubic", ["--per-channel", "--recovery", "cubic"]),
            (f"pose, {line}, compressed", ["--recovery", line, "--compress"]),
            ("pose, cubic, compressed", ["--recovery", "cubic", "--compress"]),
            (f"per-channel, {line}, compressed", ["--per-channel", "--recovery", line, "--compress"]),
            ("per-channel, cubic, compressed", ["--per-channel", "--recovery", "cubic", "--compress"]),
            (f"per-channel, {line}, compressed lossless",
             ["--per-channel", "--recovery", line, "--compress", "--grid-mm", "0"]),
            ("per-channel, cubic, compressed lossless",
             ["--per-channel", "--recovery", "cubic", "--compress", "--grid-mm", "0"]),
            (f"pose, {line}, compressed, fine grid", ["--recovery", line, "--compress", "--grid-mm", "0.0001"]),
            (f"per-channel, {line}, compressed, fine grid",
             ["--per-channel", "--recovery", line, "--compress", "--grid-mm", "0.0001"]),
            (f"per-channel, {line}, shared", ["--per-channel", "--share-keys", "--recovery", line]),
            ("per-channel, cubic, shared", ["--per-channel", "--share-keys", "--recovery", "cubic"]),
            (f"per-channel, {line}, shared, compressed",
             ["--per-channel", "--share-keys", "--recovery", line, "--compress"]),
            ("per-channel, cubic, shared, compressed",
             ["--per-channel", "--share-keys", "--recovery", "cubic", "--compress"]),
        ]:
            out = f"{OUT}/{name}.mokey-{count}-{label.replace(', ', '-')}.glb"
            m = mokey_export(path, read, out, ["--count", str(count), *extra])
            ladder.append((label, count, m))
    measured = []
    for label, glb in peers:
        p = played(glb, source, metres, turned)
        k = max(2, round(p["keys_per_channel"]))
        same = {}
        for mlabel, extra in [
            ("pose, cubic", ["--recovery", "cubic"]),
            (f"per-channel, {line}", ["--per-channel", "--recovery", line]),
            ("per-channel, cubic", ["--per-channel", "--recovery", "cubic"]),
        ]:
            out = f"{OUT}/{name}.same-{k}-{mlabel.replace(', ', '-')}.glb"
            same[mlabel] = mokey_export(path, read, out, ["--count", str(k), *extra])
            # Every file Mokey wrote counts for the same bytes.
            ladder.append((mlabel, k, same[mlabel]))
        measured.append((label, p, k, same))
    for label, p, k, same in measured:
        fits = [(m["mean_error_mm"], l, c, m["bytes"]) for l, c, m in ladder if m["bytes"] <= p["bytes"]]
        best_bytes = min(fits) if fits else None
        rows.append((name, frames, label, p, k, same, best_bytes, line))

print("| motion | peer | peer keys / channel (% of frames) | peer bytes | peer error | Mokey at those keys: pose cubic / per-channel linear (slerp on the skeleton) / per-channel cubic | best ÷ peer | Mokey at ≤ those bytes (what, keys) | ÷ peer |")
print("| --- | --- | ---: | ---: | ---: | --- | ---: | --- | ---: |")
for name, frames, label, p, k, same, best_bytes, line in rows:
    errs = [same[m]["mean_error_mm"] for m in ("pose, cubic", f"per-channel, {line}", "per-channel, cubic")]
    best = min(errs)
    peer = p["mean_error_mm"]
    ratio = best / peer if peer > 0 else (1.0 if best == 0 else float("inf"))
    if best_bytes:
        e, l, c, b = best_bytes
        at_bytes = f"{e:.4g} mm ({l}, {c} keys, {b} B)"
        ratio_bytes = f"{e / peer:.3g}" if peer > 0 else ("1" if e == 0 else "—")
    else:
        at_bytes, ratio_bytes = "none as small", "—"
    print(
        f"| {name} | {label} | {p['keys_per_channel']:.1f} ({100 * p['keys_per_channel'] / frames:.1f} %) | {p['bytes']} | {peer:.4g} mm "
        f"| {' / '.join(f'{x:.4g}' for x in errs)} | {ratio:.3g} | {at_bytes} | {ratio_bytes} |"
    )
PY
