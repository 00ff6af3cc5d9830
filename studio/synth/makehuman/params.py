"""Body parameters of the MakeHuman body, random sampling, and the fixed catalogue of bodies."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.errors import InputError

SUITS_FEMALE = ("female_casualsuit01", "female_casualsuit02", "female_elegantsuit01",
                "female_sportsuit01")
SUITS_MALE = ("male_casualsuit04", "male_casualsuit05", "male_elegantsuit01", "male_worksuit01")
SHOES = ("shoes01", "shoes06")
HAIR = ("afro01", "bob02", "long01", "ponytail01", "short02")
N_CATALOGUE = 30
HEIGHT_SLIDER = (0.25, 0.75)
CATALOGUE_SEED = 20240611


@dataclass(frozen=True)
class BodyParams:
    """MakeHuman macro sliders (each in [0, 1], MakeHuman's meaning) plus proxies.

    gender: 0 female .. 1 male. age: 0.5 = 25 years, 1 = 90 years (only adult targets are
    shipped, so age must be >= 0.5). muscle, weight, proportions: 0.5 is average.
    height: 0 shortest .. 1 tallest plausible adult. It maps linearly onto MakeHuman's height
    slider range [0.25, 0.75] (``HEIGHT_SLIDER``): the full slider spans about 1.3 to 2.4 m.
    clothes: names of garment proxies (a suit and shoes, see ``studio/assets/makehuman/proxies``).
    hair: a hair proxy name or None.
    """

    gender: float = 0.5
    age: float = 0.5
    muscle: float = 0.5
    weight: float = 0.5
    height: float = 0.5
    proportions: float = 0.5
    clothes: tuple[str, ...] = ()
    hair: str | None = None

    def __post_init__(self):
        for field in ("gender", "age", "muscle", "weight", "height", "proportions"):
            v = getattr(self, field)
            if not 0.0 <= v <= 1.0:
                raise InputError(f"body parameter {field}={v} is outside [0, 1]")
        if self.age < 0.5:
            raise InputError(f"body parameter age={self.age}: only adult bodies (age >= 0.5, "
                             "25 years or older) are shipped")
        object.__setattr__(self, "clothes", tuple(self.clothes))


def sample_body(rng: np.random.Generator) -> BodyParams:
    """A random adult body: varied shape, a suit matching the gender, shoes, hair or none."""
    gender = float(rng.uniform(0.0, 1.0))
    suits = SUITS_MALE if gender >= 0.5 else SUITS_FEMALE
    clothes = (str(rng.choice(suits)), str(rng.choice(SHOES)))
    hair = None if rng.random() < 0.2 else str(rng.choice(HAIR))
    return BodyParams(gender=gender, age=float(rng.uniform(0.5, 0.8)),
                      muscle=float(rng.uniform(0.2, 0.8)), weight=float(rng.uniform(0.15, 0.85)),
                      height=float(rng.uniform(0.0, 1.0)), proportions=float(rng.uniform(0.2, 1.0)),
                      clothes=clothes, hair=hair)


def body_ids() -> list[str]:
    """The fixed catalogue of bodies, ``"mh00" .. "mh29"`` (split train/test by these)."""
    return [f"mh{i:02d}" for i in range(N_CATALOGUE)]


def body_params(body_id: str) -> BodyParams:
    """The catalogue body ``body_id``; the same parameters on every machine and run."""
    if body_id not in body_ids():
        raise InputError(f"unknown MakeHuman body id {body_id!r} (expected mh00 .. mh{N_CATALOGUE - 1})")
    return sample_body(np.random.default_rng([CATALOGUE_SEED, int(body_id[2:])]))
