#!/usr/bin/env python
"""Pack the MakeHuman CC0 assets of ../shared into compact run-time files under studio/assets.

Reads  /work/shared/assets/makehuman (base.obj, default.mhskel, default_weights.mhw,
       targets/macrodetails.tar.xz, clothes/, hair/) and /work/shared/assets/bvh.
Writes studio/assets/makehuman/body.npz       base mesh, body triangles, body-bone joints and
                                              merged skin weights, adult macro targets
       studio/assets/makehuman/proxies/*.npz  garments, shoes and hair as .mhclo bindings
       studio/assets/motions/*.bvh            BVH clips subsampled to 30 fps

Macro targets: the adult (young/old) gender x muscle x weight x height x proportions targets
and the ethnic targets averaged over the three ethnicities (MakeHuman's default 1/3 each).
They span a low-rank space, so they are stored as an int8 orthogonal basis (SVD, per-row
scale) plus float32 coefficients refitted to that quantised basis.

Usage:  .venv/bin/python scripts/pack_makehuman_assets.py [--shared /work/shared/assets]
"""
from __future__ import annotations

import argparse
import json
import re
import tarfile
from pathlib import Path

import numpy as np

N_VERTS = 19158
N_HI_ROWS = 16          # leading basis rows (largest singular values) stored as int16
BODY_BONES = [
    "root", "spine05", "spine04", "spine03", "spine02", "spine01", "neck01", "neck02", "neck03",
    "head",
] + [f"{b}.{s}" for s in "LR" for b in (
    "clavicle", "shoulder01", "upperarm01", "upperarm02", "lowerarm01", "lowerarm02", "wrist",
    "pelvis", "upperleg01", "upperleg02", "lowerleg01", "lowerleg02", "foot")]
SUITS = ["female_casualsuit01", "female_casualsuit02", "female_elegantsuit01",
         "female_sportsuit01", "male_casualsuit04", "male_casualsuit05", "male_elegantsuit01",
         "male_worksuit01"]
SHOES = ["shoes01", "shoes06"]
HAIR = ["afro01", "bob02", "long01", "ponytail01", "short02"]
MOTIONS = {  # shipped name -> source file (relative to the shared assets)
    "cmu_35_01_walk": "bvh/35_01_walk.bvh",
    "cmu_08_05_walk": "bvh/08_05_walk.bvh",
    "cmu_16_27_fastwalk_turn": "bvh/16_27_fastwalk_90deg_left_turn.bvh",
    "cmu_16_34_slow_walk_stop": "bvh/16_34_slow_walk_stop.bvh",
    "cmu_09_01_run": "bvh/09_01_run.bvh",
    "cmu_03_01_walk_daz": "bvh/cmu_03_01_walk_uneven_terrain_daz.bvh",
    "mh_walk1": "makehuman/walk1.bvh",
    "mh_zombiewalk1": "makehuman/zombieWalk1.bvh",
}


def read_obj(path: Path) -> tuple[np.ndarray, dict[str, list[list[int]]]]:
    """Vertices ``(V, 3)`` and polygons (0-based vertex indices) per face group."""
    verts, groups, group = [], {}, "default"
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("g "):
            group = line.split()[1]
        elif line.startswith("f "):
            groups.setdefault(group, []).append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
    return np.asarray(verts), groups


def triangulate(polys: list[list[int]]) -> np.ndarray:
    """Fan-split polygons into ``(T, 3)`` triangles."""
    return np.asarray([[p[0], p[i], p[i + 1]] for p in polys for i in range(1, len(p) - 1)])


def driven_ancestor(bone: str, bones: dict) -> str:
    while bone not in BODY_BONES:
        bone = bones[bone]["parent"]
    return bone


def pack_skeleton(src: Path) -> dict:
    skel = json.loads((src / "default.mhskel").read_text())
    bones, joints = skel["bones"], skel["joints"]
    out = {"bone_names": np.asarray(BODY_BONES),
           "bone_parents": np.asarray([BODY_BONES.index(bones[b]["parent"]) if bones[b]["parent"]
                                       else -1 for b in BODY_BONES])}
    for end in ("head", "tail"):
        refs = [joints[bones[b][end]] for b in BODY_BONES]
        out[f"{end}_refs"] = np.concatenate(refs).astype(np.uint16)
        out[f"{end}_ptr"] = np.cumsum([0] + [len(r) for r in refs]).astype(np.int32)
    weights = json.loads((src / "default_weights.mhw").read_text())["weights"]
    dense = np.zeros((N_VERTS, len(BODY_BONES)))
    for bone, pairs in weights.items():
        col = BODY_BONES.index(driven_ancestor(bone, bones))
        idx, w = np.asarray(pairs).T
        np.add.at(dense[:, col], idx.astype(int), w)
    unweighted = dense.sum(1) == 0
    dense[unweighted, BODY_BONES.index("root")] = 1.0   # joint cubes etc.: never drawn
    dense /= dense.sum(1, keepdims=True)
    rows, cols = np.nonzero(dense > 1e-4)
    out.update(weight_rows=rows.astype(np.uint16), weight_cols=cols.astype(np.uint8),
               weight_vals=dense[rows, cols].astype(np.float32))
    print(f"skeleton: {len(BODY_BONES)} body bones, {len(rows)} weights, "
          f"{unweighted.sum()} unweighted vertices bound to root")
    return out


def macro_target_names(names: list[str]) -> list[str]:
    """The adult macro targets: ethnic averages and universal/height/proportions."""
    keep = [n for n in names if n.endswith(".target") and re.search(r"-(young|old)-", n)
            and not re.search(r"/(african|asian|caucasian)-", n)]
    return sorted(keep)


def parse_target(data: bytes) -> np.ndarray:
    """A .target file ("index dx dy dz" lines) as a dense ``(V, 3)`` delta, decimetres."""
    delta = np.zeros((N_VERTS, 3))
    rows = [line.split() for line in data.decode().splitlines() if line and line[0].isdigit()]
    if rows:
        a = np.asarray(rows, dtype=float)
        delta[a[:, 0].astype(int)] = a[:, 1:4]
    return delta


def pack_targets(src: Path) -> dict:
    with tarfile.open(src / "targets" / "macrodetails.tar.xz") as tar:
        members = {m.name: m for m in tar.getmembers() if m.isfile()}
        names = macro_target_names(list(members))
        deltas = {n: parse_target(tar.extractfile(members[n]).read()) for n in names}
        for g in ("female", "male"):
            for a in ("young", "old"):
                eth = [parse_target(tar.extractfile(members[f"macrodetails/{e}-{g}-{a}.target"]).read())
                       for e in ("african", "asian", "caucasian")]
                deltas[f"macrodetails/ethnic-{g}-{a}.target"] = np.mean(eth, axis=0)
    keys = sorted(deltas)
    A = np.stack([deltas[k].ravel() for k in keys])
    _, s, vt = np.linalg.svd(A, full_matrices=False)
    rank = int((s > 1e-7 * s[0]).sum())
    basis = vt[:rank]
    hi, lo, bq = _quantise(basis, N_HI_ROWS)
    coef = np.linalg.lstsq(bq.T, A.T, rcond=None)[0].T      # refit to the quantised basis
    err = np.linalg.norm((coef @ bq - A).reshape(len(keys), N_VERTS, 3), axis=2).max()
    print(f"targets: {len(keys)} adult macro targets, rank {rank}, "
          f"max vertex error after quantisation {err * 100:.2f} mm")
    short = [k.removeprefix("macrodetails/").removesuffix(".target") for k in keys]
    return {"target_names": np.asarray(short), "target_coef": coef.astype(np.float32),
            "target_basis_hi": hi[0], "target_scale_hi": hi[1],
            "target_basis_lo": lo[0], "target_scale_lo": lo[1]}


def _quantise(basis: np.ndarray, n_hi: int):
    """Rows ``< n_hi`` as int16, the rest as int8, each with a per-row scale; and the dequantised basis."""
    parts, deq = [], []
    for rows, dtype, qmax in ((basis[:n_hi], np.int16, 32767.0), (basis[n_hi:], np.int8, 127.0)):
        scale = (np.abs(rows).max(1) / qmax).astype(np.float32)
        q = np.round(rows / scale[:, None]).astype(dtype)
        parts.append((q, scale))
        deq.append(q * scale[:, None].astype(np.float64))
    return parts[0], parts[1], np.concatenate(deq)


def parse_mhclo(path: Path) -> dict:
    """A .mhclo binding: refs/weights/offsets per proxy vertex, scale refs, deleted base verts."""
    refs, weights, offsets, deleted, scales = [], [], [], [], {}
    mode = None
    for line in path.read_text().splitlines():
        tok = line.split()
        if not tok or tok[0].startswith("#"):
            continue
        if tok[0] in ("x_scale", "y_scale", "z_scale"):
            scales[tok[0][0]] = (int(tok[1]), int(tok[2]), float(tok[3]))
        elif tok[0] == "verts":
            mode = "verts"
        elif tok[0] == "delete_verts":
            mode = "delete"
        elif mode == "verts" and len(tok) == 9:
            refs.append([int(t) for t in tok[:3]])
            weights.append([float(t) for t in tok[3:6]])
            offsets.append([float(t) for t in tok[6:9]])
        elif mode == "verts" and len(tok) == 1:
            refs.append([int(tok[0])] * 3)
            weights.append([1.0, 0.0, 0.0])
            offsets.append([0.0, 0.0, 0.0])
        elif mode == "delete" and tok[0].isdigit():
            deleted.extend(_delete_ranges(tok))
        elif mode == "delete" or (mode == "verts" and not tok[0].isdigit()):
            mode = None if mode == "delete" else mode    # 'material ...' may sit inside verts
    return {"refs": np.asarray(refs, np.uint16), "weights": np.asarray(weights, np.float32),
            "offsets": np.asarray(offsets, np.float32),
            "scale_refs": np.asarray([scales[a][:2] for a in "xyz"], np.uint16),
            "scale_den": np.asarray([scales[a][2] for a in "xyz"], np.float32),
            "delete_verts": np.asarray(sorted(set(deleted)), np.uint16)}


def _delete_ranges(tok: list[str]) -> list[int]:
    """MakeHuman's delete_verts lines: single indices and 'a - b' ranges."""
    out, i = [], 0
    while i < len(tok):
        if i + 2 < len(tok) and tok[i + 1] == "-":
            out.extend(range(int(tok[i]), int(tok[i + 2]) + 1))
            i += 3
        else:
            out.append(int(tok[i]))
            i += 1
    return out


def pack_proxy(folder: Path, kind: str, out_dir: Path) -> None:
    name = folder.name
    binding = parse_mhclo(folder / f"{name}.mhclo")
    verts, groups = read_obj(folder / f"{name}.obj")
    faces = triangulate([p for polys in groups.values() for p in polys])
    if len(verts) != len(binding["refs"]):
        raise SystemExit(f"{folder}: {len(verts)} obj vertices but {len(binding['refs'])} bindings")
    tags = [line.split(None, 1)[1].strip().lower() for line in
            (folder / f"{name}.mhclo").read_text().splitlines() if line.startswith("tag ")]
    np.savez_compressed(out_dir / f"{name}.npz", kind=kind, tags=np.asarray(tags),
                        faces=faces.astype(np.uint16), **binding)
    print(f"proxy {name}: {len(verts)} vertices, {len(faces)} triangles, "
          f"{len(binding['delete_verts'])} deleted body vertices")


def subsample_bvh(src: Path, dst: Path, fps: float = 30.0) -> None:
    """Copy a BVH keeping every k-th frame (k = round(file fps / fps)), frame 0 included."""
    text = src.read_text()
    head, motion = text.split("MOTION", 1)
    lines = [ln for ln in motion.strip().splitlines() if ln.strip()]
    frame_time = float(lines[1].split(":")[1])
    step = max(1, round(1.0 / (frame_time * fps)))
    rows = lines[2::step]
    dst.write_text(f"{head}MOTION\nFrames: {len(rows)}\nFrame Time: {frame_time * step:.6f}\n"
                   + "\n".join(r.strip() for r in rows) + "\n")
    print(f"motion {dst.stem}: {len(lines) - 2} -> {len(rows)} frames at {1 / (frame_time * step):.0f} fps")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=Path("/work/shared/assets"))
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "studio" / "assets")
    args = ap.parse_args()
    src = args.shared / "makehuman"
    mh_dir, proxy_dir, motion_dir = args.out / "makehuman", args.out / "makehuman" / "proxies", args.out / "motions"
    for d in (mh_dir, proxy_dir, motion_dir):
        d.mkdir(parents=True, exist_ok=True)
    verts, groups = read_obj(src / "base.obj")
    body = {"base_verts": verts.astype(np.float32),
            "body_faces": triangulate(groups["body"]).astype(np.uint16)}
    print(f"base mesh: {len(verts)} vertices, {len(body['body_faces'])} body triangles")
    body.update(pack_skeleton(src))
    body.update(pack_targets(src))
    np.savez_compressed(mh_dir / "body.npz", **body)
    for name in SUITS:
        pack_proxy(src / "clothes" / name, "suit", proxy_dir)
    for name in SHOES:
        pack_proxy(src / "clothes" / name, "shoes", proxy_dir)
    for name in HAIR:
        pack_proxy(src / "hair" / name, "hair", proxy_dir)
    for name, rel in MOTIONS.items():
        subsample_bvh(args.shared / rel, motion_dir / f"{name}.bvh")
    total = sum(p.stat().st_size for d in (mh_dir, motion_dir) for p in d.rglob("*") if p.is_file())
    print(f"total {total / 1e6:.2f} MB in {mh_dir} and {motion_dir}")


if __name__ == "__main__":
    main()
