"""A tiny stand-in "person" for the canonical-CNN tests: capsules and a sphere that walk.

Not a body model; just enough shape (legs, arms, head, torso) to exercise
canonicalisation, datasets and training without the MakeHuman assets.
"""

from __future__ import annotations

import numpy as np


def _capsule(radius, length, count=(8, 8)):
    import trimesh

    m = trimesh.creation.capsule(height=length, radius=radius, count=count)
    v = np.asarray(m.vertices, float)
    v[:, 2] -= v[:, 2].min()  # from z = 0 (joint) down to -length - 2r after the flip below
    v[:, 2] *= -1
    return v, np.asarray(m.faces, np.int64)


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


class StandInPerson:
    """Capsule person of height about ``1.7 * scale`` m walking in place along +y."""

    def __init__(self, scale=1.0, width=1.0, n_frames=24):
        self.scale, self.width, self.n_frames = scale, width, n_frames
        s, w = scale, width
        self.parts = [  # (vertices, faces, joint (3,), swing amplitude rad, phase)
            (*_capsule(0.07 * s, 0.72 * s), np.array([-0.1 * w * s, 0, 0.9 * s]), 0.5, 0.0),
            (*_capsule(0.07 * s, 0.72 * s), np.array([0.1 * w * s, 0, 0.9 * s]), 0.5, np.pi),
            (*_capsule(0.05 * s, 0.6 * s), np.array([-0.25 * w * s, 0, 1.45 * s]), 0.4, np.pi),
            (*_capsule(0.05 * s, 0.6 * s), np.array([0.25 * w * s, 0, 1.45 * s]), 0.4, 0.0),
        ]
        torso_v, torso_f = _capsule(0.16 * w * s, 0.45 * s)
        self.torso = (torso_v + [0, 0, 1.5 * s], torso_f)
        import trimesh

        head = trimesh.creation.icosphere(subdivisions=2, radius=0.11 * s)
        self.head = (np.asarray(head.vertices) + [0, 0, 1.6 * s], np.asarray(head.faces, np.int64))
        faces, off = [], 0
        for v, f, *_ in self.parts + [self.torso, self.head]:
            faces.append(f + off)
            off += len(v)
        self.faces = np.concatenate(faces)

    def pose(self, frame: float, rng=None) -> np.ndarray:
        """(V, 3) float, world vertices at fractional ``frame`` (rng adds a little joint noise)."""
        t = 2 * np.pi * frame / self.n_frames
        out = []
        for v, _f, joint, amp, phase in self.parts:
            a = amp * np.sin(t + phase) + (rng.normal(0, 0.05) if rng is not None else 0.0)
            out.append(v @ _rot_x(a).T + joint)
        out += [self.torso[0], self.head[0]]
        return np.concatenate(out)

    def vertices(self, frame: int) -> np.ndarray:
        return self.pose(float(frame))


class StandInSource:
    """A :class:`studio.synth.dataset.CharacterSource` of stand-in people."""

    def __init__(self, n_bodies=5, n_motions=3):
        self.bodies = {f"b{i}": (0.9 + 0.05 * i, 0.9 + 0.06 * i) for i in range(n_bodies)}
        self.motions = {f"m{i}": 16 + 4 * i for i in range(n_motions)}

    def body_ids(self):
        return list(self.bodies)

    def motion_names(self):
        return list(self.motions)

    def character(self, body_id, motion, variant=0):
        scale, width = self.bodies[body_id]
        return StandInPerson(scale, width, self.motions[motion])


def tiny_dataset_config():
    """The tiny dataset configuration the dataset tests share (32 texels, 96x72 views, b1/m2 held out)."""
    from studio.synth.dataset import DatasetConfig

    return DatasetConfig(n=32, image_size=(96, 72), poses_per_character=2, views_per_pose=4, shard_size=8,
                         test_bodies=("b1",), test_motions=("m2",))


def make_tiny_dataset(out, n_train: int = 16, n_test: int = 8):
    """A tiny stand-in dataset at ``out`` (:func:`tiny_dataset_config`); returns ``out``."""
    from studio.synth.dataset import generate_dataset

    generate_dataset(out, StandInSource(), tiny_dataset_config(), n_train=n_train, n_test=n_test)
    return out
