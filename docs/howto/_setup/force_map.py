"""A small synthetic force map for the report how-to and the gallery's
screenshot: ``map.h5``, one group per curve (approach and retract, the force
route), each with its grid position in the attributes ``position_x`` and
``position_y`` [m] and the lever's ``spring_constant`` [N/m].

The force is the Hertz paraboloid's closed form, F = 4/3 E* sqrt(R) d^1.5
(Johnson 1985, section 4.2), with the lever's deflection F / k taken out of
the stage's advance; a stiff sample with a soft inclusion, and three curves
that never reach the surface.
"""

import math

import h5py
import numpy as np

K, R = 0.02, 5e-6  # lever stiffness [N/m], tip radius [m]


def record(E_star, rng, n=400, travel=2e-6, x0=1.2e-6):
    a = np.concatenate([np.linspace(0, travel, n), np.linspace(travel, 0, n)])
    d = np.linspace(-x0, travel, 20000)
    F = 4.0 / 3.0 * E_star * math.sqrt(R) * np.maximum(d, 0.0) ** 1.5
    f = np.interp(a - x0, d + F / K, F) if E_star > 0 else np.zeros_like(a)
    return a, f + 2e-10 + 5e-12 * rng.standard_normal(a.size)


def write_map(path, nx=12, ny=10, pitch=1e-6, seed=1):
    rng = np.random.default_rng(seed)
    with h5py.File(path, "w") as h5:
        for i in range(nx * ny):
            ix, iy = i % nx, i // nx
            soft = math.exp(-((ix - 7) ** 2 + (iy - 4) ** 2) / 6.0)
            E = 0.0 if i in (5, 61, 100) else 12e3 * (1 - 0.8 * soft) * rng.lognormal(0, 0.05)
            a, f = record(E, rng)
            g = h5.create_group(f"c{i:04d}")
            g["force"] = f
            g["base_position"] = a
            g["segment"] = np.array(["approach"] * (a.size // 2) + ["retract"] * (a.size // 2),
                                    dtype="S8")
            g.attrs.update(position_x=ix * pitch, position_y=iy * pitch, spring_constant=K)


if __name__ == "__main__":
    write_map("map.h5")
