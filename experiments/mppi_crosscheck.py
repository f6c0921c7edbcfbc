"""Cross-check of our MPPI (ppc_flight.baselines.mppi) against pytorch_mppi on car up the hill.

Both run in the same closed loop (:func:`ppc_flight.carhill.episode.run_episode`: the same true
car, friction draws and observation noise per seed) on the same particle filter
(:class:`~ppc_flight.core.controller.RecedingHorizonController`), warm-started the same way (shift
by one, append zero); only the MPPI differs.  Matching settings: K samples, horizon N = 20 control
intervals, noise std sigma, temperature lambda, one update per control step (the first step too),
Williams' control-cost term on (pytorch_mppi always has it: ``control_cost = 1`` in ours), one
stochastic rollout per sample (ours: R = 1 replicate; pytorch_mppi: its dynamics draws the
friction), the initial state drawn from the filter posterior (ours) / the posterior mean
(pytorch_mppi).  pytorch_mppi gets a torch port of the car's interval (5 Euler steps of (20) at
one friction draw, the planner's state-box treatment as an extra state: the penalty accrued, or
+inf when rejected) and the running cost ``e' Q e + penalty`` of the kernel (21).

    PYTHONPATH=. .venv/bin/python experiments/mppi_crosscheck.py [--config hard] [--seeds 10]
        [--samples 1000] [--sigma 2] [--lambda 1] [--steps 60]

Prints, per implementation: closed-loop success rate (95 % Wilson interval), goal reached, median
time to goal, mean closed-loop cost and the median compute per step; needs ``torch`` and
``pytorch-mppi`` (``pip install 'ppc-flight[baselines]'``).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from ppc_flight.baselines.mppi import MPPIConfig, MPPIPlanner
from ppc_flight.carhill import dynamics
from ppc_flight.carhill.entry import closed_loop_cost
from ppc_flight.carhill.problem import setting
from ppc_flight.core.controller import RecedingHorizonController
from ppc_flight.core.planner import Plan
from ppc_flight.carhill.config import load_config, with_overrides
from ppc_flight.carhill.episode import closed_loop_metrics, run_episode, seed_streams
from ppc_flight.core.stats import wilson_interval


def torch_car(p: dynamics.CarParams, cfg, torch, generator):
    """pytorch_mppi's ``dynamics(state (K, 3), u (K, 1))`` and ``running_cost``: the state is
    ``(z, zdot, box cost of the interval)``; friction drawn per sample and call."""
    sd, mean = cfg.model.friction_std, cfg.model.friction_mean

    def step(state, u):
        z, zd = state[:, 0], state[:, 1]
        fric = mean + sd * torch.randn(z.shape, generator=generator, dtype=z.dtype)
        uu = u[:, 0]
        box = torch.zeros_like(z)
        for _ in range(p.substeps):
            hp = torch.where(z < 0, 2 * z + 1, (1 + 5 * z * z) ** -1.5)
            d = 1 + hp * hp
            s = torch.sign(zd) if p.coulomb else torch.sign(z)
            a = uu / (p.mass_kg * torch.sqrt(d)) - p.g_mps2 * (hp + fric * s) / d
            z, zd = z + p.dt_s * zd + 0.5 * p.dt_s ** 2 * a, zd + p.dt_s * a
            ez = torch.clamp(torch.maximum(z - p.z_hi, p.z_lo - z), min=0)
            ezd = torch.clamp(torch.maximum(zd - p.zdot_hi, p.zdot_lo - zd), min=0)
            out = (ez > 0) | (ezd > 0)
            if p.bound_mode == dynamics.BOUND_REJECT:
                box = torch.where(out, torch.full_like(box, float("inf")), box)
            elif p.bound_mode == dynamics.BOUND_PENALTY:
                box = box + p.penalty_weight * (ez * ez + ezd * ezd)
            elif p.bound_mode == dynamics.BOUND_CLAMP:
                raise SystemExit("the torch port has no 'clamp' box; use a config with "
                                 "reject, penalty or none")
        return torch.stack([z, zd, box], dim=1)

    def running_cost(state, u):
        ez, ezd = state[:, 0] - p.goal_z, state[:, 1] - p.goal_zdot
        return p.q_z * ez * ez + p.q_zdot * ezd * ezd + state[:, 2]

    return step, running_cost


class TorchMPPIPlanner:
    """pytorch_mppi as a :class:`~ppc_flight.core.planner.Planner`: its nominal set to our warm
    start, one ``command`` from the posterior mean, the updated nominal as the plan."""

    def __init__(self, cfg, config: MPPIConfig, seed: int):
        import torch
        from pytorch_mppi import MPPI

        self.torch = torch
        torch.set_num_threads(1)
        self.generator = torch.Generator().manual_seed(seed)
        torch.manual_seed(seed)
        step, cost = torch_car(dynamics.planner_params(cfg), cfg, torch, self.generator)
        self.mppi = MPPI(step, cost, 3, torch.tensor([[config.sigma[0] ** 2]], dtype=torch.float64),
                         num_samples=config.samples, horizon=cfg.planner.horizon,
                         lambda_=config.temperature, u_min=torch.tensor([-cfg.model.u_max]),
                         u_max=torch.tensor([cfg.model.u_max]), device="cpu")

    def plan(self, u_init, replicates, y, rng) -> Plan:
        t = self.torch
        self.mppi.U = t.tensor(u_init, dtype=t.float64)
        x = replicates.start.mean()
        self.mppi.command(t.tensor([x[0], x[1], 0.0], dtype=t.float64),
                          shift_nominal_trajectory=False)
        u = self.mppi.U.numpy().copy()
        return Plan(np.clip(u, -self.mppi.u_max.item(), self.mppi.u_max.item()), {}, self.mppi.K)

    def warm_up(self, u_init, replicates, y, rng) -> None:
        """Nothing to compile (pytorch_mppi runs in torch)."""


def run(cfg, name: str, config: MPPIConfig, seeds: int) -> dict:
    s = setting(cfg)
    rows = []
    for seed in range(seeds):
        planner = (MPPIPlanner(s.problem, config) if name == "ours"
                   else TorchMPPIPlanner(cfg, config, seed))
        controller = RecedingHorizonController.for_setting(s, planner)
        plant_rng, ctrl_rng, _, _ = seed_streams(seed)
        plant, loop = run_episode(cfg, controller, plant_rng, ctrl_rng)
        states = np.array(plant.states)
        row = closed_loop_metrics(cfg, states)
        row.update(cost=closed_loop_cost(cfg, states),
                   step_ms=float(np.median([d.wall_s for d in loop.decisions[1:]]) * 1e3))
        rows.append(row)
    wins = sum(r["success"] for r in rows)
    times = [r["time_to_goal_s"] for r in rows if r["time_to_goal_s"] is not None]
    return {"mppi": name, "seeds": seeds, "success_rate": wins / seeds,
            "success_ci95": [round(v, 3) for v in wilson_interval(wins, seeds)],
            "reached_goal_rate": len(times) / seeds,
            "median_time_to_goal_s": float(np.median(times)) if times else None,
            "mean_cost": float(np.mean([r["cost"] for r in rows])),
            "median_step_ms": float(np.median([r["step_ms"] for r in rows]))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="hard")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--sigma", type=float, default=2.0)
    ap.add_argument("--lambda", dest="lam", type=float, default=1.0)
    ap.add_argument("--steps", type=int, default=None)
    args = ap.parse_args(argv)
    try:
        import pytorch_mppi  # noqa: F401
        import torch  # noqa: F401
    except ImportError as e:
        print(f"mppi_crosscheck: needs torch and pytorch-mppi ({e})", file=sys.stderr)
        return 2
    cfg = with_overrides(load_config(args.config), steps=args.steps)
    config = MPPIConfig(samples=args.samples, iterations=1, replicates=1, sigma=(args.sigma,),
                        temperature=args.lam, control_cost=1.0)
    results = [run(cfg, name, config, args.seeds) for name in ("ours", "pytorch_mppi")]
    print(json.dumps({"config": cfg.name, "steps": cfg.experiment.steps, "samples": args.samples,
                      "sigma": args.sigma, "lambda": args.lam, "results": results}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
