"""Probe: FIRE relaxation for the packing generator (iteration counts, CPU)."""
import math, sys, time, argparse
import numpy as np
from dem_size.core import BondSet, ModelParameters, Platens, Simulation, simulation
from dem_size.core.libm import cos_sin, power
from dem_size.core.params import AGGREGATE, MORTAR
from dem_size.specimen import generate as g
from dem_size.config.material import load_material

ap = argparse.ArgumentParser()
ap.add_argument("--d", type=float, default=30.0)
ap.add_argument("--hd", type=float, default=2.0)
ap.add_argument("--seed", type=int, default=0)
ap.add_argument("--stages", type=int, default=24)
ap.add_argument("--steps", type=int, default=300)
ap.add_argument("--grow", choices=["damped", "fire"], default="damped")
ap.add_argument("--relax", choices=["damped", "fire"], default="fire")
ap.add_argument("--dtmax", type=float, default=2.0, help="x the packing dt")
ap.add_argument("--mass", choices=["real", "r"], default="real")
ap.add_argument("--start", type=float, default=0.45)
ap.add_argument("--maxit", type=int, default=20000)
a = ap.parse_args()

grading = load_material().grading()
D, H, margin = g.coring_mould(a.d * 1e-3, a.hd * a.d * 1e-3, grading)
searches = [0]
orig_c = Simulation._candidates
def counted(self, *args, **kw):
    searches[0] += 1
    return orig_c(self, *args, **kw)
Simulation._candidates = counted
if a.mass == "r":
    orig_m = Simulation._set_masses
    def scaled(self):
        orig_m(self)
        f = (self.radius.min() / self.radius) ** 2
        self.mass = self.mass * f; self.inertia = self.inertia * f
        self.inv_mass = 1.0 / self.mass; self.inv_inertia = 1.0 / self.inertia
    Simulation._set_masses = scaled

g.pack_cylinder(0.02, 0.02, grading, 0, threads=1)  # compile
searches[0] = 0
t0 = time.process_time()
rng = np.random.default_rng(a.seed)
cyl = math.pi * D ** 2 / 4 * H
solid = g.SOLID_FRACTION * cyl
d_agg = g.fuller_diameters(rng, *grading.aggregate_diameters, grading.fuller_exponent,
                           grading.aggregate_volume_fraction * solid)
d_mor = g.uniform_diameters(rng, *grading.mortar_diameters,
                            solid - math.pi / 6 * float(np.sum(power(d_agg, 3.0))))
radius = 0.5 * np.concatenate([d_agg, d_mor])
phase = np.concatenate([np.full(len(d_agg), AGGREGATE), np.full(len(d_mor), MORTAR)]).astype(np.int8)
start = a.start
r0 = start * radius
rho = np.sqrt(rng.random(len(radius))) * (D / 2 - r0)
ang = rng.random(len(radius)) * 2 * math.pi
z = r0 + rng.random(len(radius)) * (H - 2 * r0)
cos, sin = cos_sin(ang)
x = np.column_stack([rho * cos, rho * sin, z])
prm = ModelParameters(phases=g.PACKING_PHASES, contact_shear_ratio=0.0, local_damping=0.7,
                      dt_safety=g.PACKING_DT_SAFETY)
sim = Simulation(x, r0, phase, BondSet.empty(), prm,
                 platens=Platens(0.0, H, 0.0, 0.0, wall_radius=D / 2),
                 threads=1, list_skin_ratio=g.PACKING_LIST_SKIN_RATIO,
                 translation_only=True, search_skin_ratio=g.PACKING_SEARCH_SKIN_RATIO)
print(f"mould {D*1e3:.0f} x {H*1e3:.0f} mm, {sim.n} spheres", flush=True)

class Fire:
    def __init__(self, sim):
        self.sim = sim
        self.dt0 = sim.dt
        self.dt = sim.dt
        self.alpha = 0.1
        self.npos = 0
        self.v = np.zeros_like(sim.x)
        self.it = 0
    def run(self, n, check=None):
        s = self.sim
        inv_m = s.inv_mass[:, None]
        for k in range(n):
            s.evaluate_forces()
            F = s.force
            P = float(np.vdot(F, self.v))
            if P > 0:
                self.npos += 1
                if self.npos > 5:
                    self.dt = min(self.dt * 1.1, a.dtmax * self.dt0)
                    self.alpha *= 0.99
            else:
                self.npos = 0
                self.dt = max(0.5 * self.dt, 0.02 * self.dt0)
                self.alpha = 0.1
                s.x -= 0.5 * self.dt * self.v
                self.v[:] = 0.0
            self.v += self.dt * F * inv_m
            vn = math.sqrt(float(np.vdot(self.v, self.v)))
            fn = math.sqrt(float(np.vdot(F, F)))
            if fn > 0:
                self.v *= (1 - self.alpha)
                self.v += (self.alpha * vn / fn) * F
            s.x += self.dt * self.v
            self.it += 1
            d2 = float(np.max(np.sum((s.x - s.x_ref) ** 2, axis=1)))
            if d2 > (0.5 * s.skin) ** 2:
                s.rebuild()
            if check is not None and self.it % 50 == 0 and check():
                return True
        return False

scales = start * power(1 / start, np.arange(1, a.stages + 1) / a.stages)
cur = start
fire = Fire(sim)
for sc in scales:
    sim.scale_radii(sc / cur); cur = sc
    if a.grow == "damped":
        sim.run(a.steps)
    else:
        fire.inv = None
        fire.run(a.steps)
sim.radius[:] = radius
sim.scale_radii(1.0)
tg = time.process_time() - t0
grow_steps = sim.step_count + fire.it
reb_g, sea_g = sim.n_rebuilds, searches[0]
print(f"growth: {grow_steps} steps, {reb_g} rebuilds, {sea_g} searches, {tg:.1f} CPU s", flush=True)
relaxed = lambda: g._relaxed(sim, D, H)
t1 = time.process_time()
if a.relax == "fire":
    it0 = fire.it
    fire.dt = fire.dt0; fire.alpha = 0.1; fire.npos = 0; fire.v[:] = 0
    ok = fire.run(a.maxit, relaxed)
    rsteps = fire.it - it0
else:
    s0 = sim.step_count; ok = False
    while sim.step_count - s0 < a.maxit:
        sim.run(500)
        if relaxed():
            ok = True; break
    rsteps = sim.step_count - s0
tr = time.process_time() - t1
mean, worst = g.overlap_ratios(sim)
vol = 4 / 3 * math.pi * power(sim.radius, 3.0)
rr = np.hypot(sim.x[:, 0], sim.x[:, 1])
bulk = (rr < D / 2 - 0.02) & (sim.x[:, 2] > 0.02) & (sim.x[:, 2] < H - 0.02)
print(f"relax: {rsteps} steps, relaxed {ok}, {sim.n_rebuilds - reb_g} rebuilds, "
      f"{searches[0] - sea_g} searches, {tr:.1f} CPU s; mean/max overlap {mean:.1e}/{worst:.1e}, "
      f"boundary {g.boundary_overlap_ratio(sim, D, H):.1e}; total {tg + tr:.1f} CPU s", flush=True)
