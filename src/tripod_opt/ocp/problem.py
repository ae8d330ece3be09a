"""The gait OCP: one cycle, direct collocation, dynamics from Pinocchio through the bridge.

What is optimised (docs/optimisation.md has the equations):

- the channels (`channels.py`): the trunk pose over the whole cycle when the trunk is ``free`` (the paper's line
  when it is ``paper``), and the two joint angles of each swing leg over its swing phase;
- the stance legs are not variables: their angles are the closed-form IK of their footholds (`motion.assembly`),
  so a stance foot cannot slip;
- the contact forces λ of the stance feet at every constraint point.

`GaitOcp` builds the NLP in four named steps — variables (channels and forces), points (the full motion and
τ_full = rnea − Σ Jᵀλ from the bridge at the transcription's constraint points), constraints (collocation
continuity and the enabled families of `constraints.py`, optionally transformed by a relaxation) and objective
(the weighted terms of `costs.py`) — and solves it with IPOPT.

Scaling (docs/model.md "Numerical notes"): decision variables are stored in units of 1 cm, 0.1 rad (trunk yaw),
1 rad (joints) and the robot's weight (forces); every constraint row is divided by its physical scale; the
objective is divided by its value at the warm start.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable

import casadi as ca
import numpy as np

from tripod_opt.config.sections import Config
from tripod_opt.model.robot import BASE_DOF, Robot
from tripod_opt.motion.assembly import assemble_phase
from tripod_opt.motion.gait import Gait, Phase
from tripod_opt.motion.trajectory import Trajectory
from tripod_opt.ocp.bridge import PinocchioBridge
from tripod_opt.ocp.builder import Parameters, Relaxation, Rows, Variables
from tripod_opt.ocp.channels import SWING_SCALE, TRUNK_SCALE, Channel, ChannelId, sparse_dm
from tripod_opt.ocp.constraints import (
    CATALOGUE,
    Box,
    ConstraintBlock,
    ConstraintFamily,
    build_families,
    is_enabled,
)
from tripod_opt.ocp.costs import CostRows, cost_terms
from tripod_opt.ocp.ipopt import (
    DEFAULT_IPOPT,
    FREE_SCHEDULE_IPOPT,
    NEAR_OPTIMUM_IPOPT,
    WARM_START_IPOPT,
    IterationHook,
    SigintDuringSolve,
)
from tripod_opt.ocp.lifted import N_U, N_Z, Lift, LiftedNlp, nlp_functions
from tripod_opt.ocp.points import Points, TrunkEnds
from tripod_opt.ocp.resample import resampled
from tripod_opt.ocp.result import SUCCESS, Iteration, OcpResult
from tripod_opt.ocp.schedule import TIMING_ROWS, Schedule
from tripod_opt.ocp.stagewise import build_stagewise, solve_stagewise
from tripod_opt.ocp.transcription import Scheme, Transcription
from tripod_opt.ocp.warmstart import ChannelSpec, InitialGuess, Motion, from_baseline, from_motion
from tripod_opt.ocp.watchdog import FREE_SCHEDULE_STALL_FACTOR, WatchdogRule


class _Stages:
    """Progress of the build: one line per finished stage with its seconds, so that a large grid (whose build
    takes minutes) shows it moving; silent without a `progress` callback."""

    def __init__(self, progress: Callable[[str], None] | None):
        self.progress, self.last = progress, time.perf_counter()

    def __call__(self, what: str) -> None:
        now = time.perf_counter()
        if self.progress is not None:
            self.progress(f"OCP: {what} ({now - self.last:.2f} s)")
        self.last = now


class GaitOcp:
    """The NLP of `gait` from `cfg.ocp`; `solve()` runs IPOPT; `trajectory()` resamples a solution.

    `relaxation` (the elastic diagnosis) transforms every row of the families that are not `hard`. `catalogue`
    lists the constraint-family classes (default: `constraints.CATALOGUE`); each enabled one in
    `[ocp.constraints]` is imposed. `start` = (name, motion t ↦ Trajectory) replaces the baseline as the initial
    guess (`warmstart.from_motion`), e.g. a solution of another grid or objective resampled with its `trajectory`;
    `near_optimum` says that motion is an optimum of a neighbouring problem, so IPOPT starts with a small barrier
    parameter (`NEAR_OPTIMUM_IPOPT`). With free durations or footholds, `start_gait` is the schedule that motion
    runs on (a coarse optimum's `chosen_gait`): the free durations and footholds start at its values, inside
    their bounds, and the motion is read phase by phase on it; without one the start runs on `gait`'s own schedule.
    """

    def __init__(self, robot: Robot, gait: Gait, cfg: Config, bridge: PinocchioBridge | None = None,
                 relaxation: Relaxation | None = None,
                 catalogue: tuple[type[ConstraintFamily], ...] = CATALOGUE,
                 start: tuple[str, Motion] | None = None, progress: Callable[[str], None] | None = None,
                 near_optimum: bool = False, start_gait: Gait | None = None):
        stage = _Stages(progress)
        self.robot, self.gait, self.cfg = robot, gait, cfg
        self.near_optimum = near_optimum and start is not None
        self.relaxation = relaxation
        self.lifted = cfg.ocp.route in ("lifted", "fatrop")  # fatrop re-orders the lifted NLP (stagewise.py)
        self.sym = ca.SX if self.lifted else ca.MX
        self.params = Parameters(self.sym)
        self.transcription = Transcription(Scheme(cfg.ocp.scheme), cfg.ocp.nodes_per_phase,
                                           cfg.ocp.points_per_interval)
        self.families = build_families(cfg, robot, gait, catalogue)  # numbers: what the verification checks
        # switched-on families left out of the NLP, checked after the solve only (`ocp.limit_rows = "screened"`)
        self.screened = tuple(f.name for f in self.families
                              if is_enabled(cfg, f) and f.screenable and cfg.ocp.limit_rows == "screened")
        self.enabled = tuple(self._parametrised(f) for f in self.families
                             if is_enabled(cfg, f) and f.name not in self.screened)
        self.bridge = bridge or PinocchioBridge(robot, hessian=cfg.ocp.hessian == "exact")
        self.free_trunk = cfg.ocp.trunk.mode == "free"
        self.schedule = Schedule.from_config(cfg, gait, start_gait if start else None)  # the free durations, feet
        self.grid = self.transcription.points(gait)
        self.guess = self._initial_guess(start)
        stage(f"initial guess ({self.guess.source}) at {self.grid.size} constraint points")
        variables, rows = Variables(self.sym), Rows()
        self.channels = self._add_channels(variables)
        self.schedule.add_variables(variables.add)
        stage(f"{len(self.channels)} channels" + (" and the schedule's variables" if self.schedule.free else ""))
        self.points = self._add_auxiliaries(variables, self._add_points(variables))
        stage("the motion and the forces at the points")
        self.blocks = self._add_constraints(variables, rows)
        stage(f"{len(self.blocks)} row blocks of {len(self.enabled)} families"
              + (f" ({', '.join(self.screened)} screened out: checked after the solve)" if self.screened else ""))
        objective = self._add_objective(variables, rows)
        stage("objective")
        self._finish(variables, rows, objective, stage)

    def _parametrised(self, family: ConstraintFamily) -> ConstraintFamily:
        """The family with its PARAMETERS fields replaced by NLP parameters holding their values."""
        if not family.PARAMETERS:
            return family
        return dataclasses.replace(family, **{
            name: self.params.add(f"{family.name}.{name}", getattr(family, name)) for name in family.PARAMETERS})

    # --- step 0: the warm start ------------------------------------------------------------

    def _channel_specs(self, on: Gait | None = None) -> dict[ChannelId, ChannelSpec]:
        """The channels and their grids: in physical time, the trunk over the cycle and each swing over its phase;
        with free timing (`schedule.py`) each phase's trunk and swing on the phase's normalised time, which starts
        and lasts as in the schedule `on` (the gait's own unless given: a start's)."""
        specs = {}
        if self.schedule.free_timing:
            unit = self.transcription.unit_grid()
            for phase in (on or self.gait).phases:
                timing = {"start_s": phase.start_s, "duration_s": phase.duration_s}
                specs[ChannelId(phase.index, trunk=True)] = ChannelSpec(unit, slice(0, BASE_DOF), False, **timing)
                if phase.is_swing:
                    cid = ChannelId(phase.index)
                    specs[cid] = ChannelSpec(unit, cid.rows(self.gait), True, **timing)
            return specs
        if self.free_trunk:
            specs[ChannelId()] = ChannelSpec(self.transcription.trunk_grid(self.gait), slice(0, BASE_DOF), False)
        for phase in self.gait.swing_phases:
            cid = ChannelId(phase.index)
            specs[cid] = ChannelSpec(self.transcription.phase_grid(phase), cid.rows(self.gait), True)
        return specs

    def _initial_guess(self, start: tuple[str, Motion] | None) -> InitialGuess:
        if start is not None:
            on = self.schedule.start_gait or self.gait  # the schedule the start's motion runs on
            grid = self.grid if on is self.gait else self.transcription.points(on)
            return from_motion(self.robot, on, start[1], self._channel_specs(on), grid, start[0])
        return from_baseline(self.robot, self.gait, self.cfg.robot.knee_branch, self.cfg.baseline.blend_fraction,
                             self._channel_specs(), self.grid)

    # --- step 1: variables -----------------------------------------------------------------

    def _channel_bounds(self, spec: ChannelSpec, boxes: list[Box] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Node bounds of a channel from the boxes of the enabled families on its coordinates (± inf elsewhere)."""
        nz = spec.rows.stop - spec.rows.start
        nodes = spec.grid.node_times
        bounds = {"q": [np.full((nz, nodes.size), -np.inf), np.full((nz, nodes.size), np.inf)],
                  "v": [np.full((nz, nodes.size), -np.inf), np.full((nz, nodes.size), np.inf)]}
        present = set()
        if boxes is None:
            boxes = [box for family in self.enabled for box in family.boxes()]
        for box in boxes:
            if self.schedule.free_timing and any(ref is not None for ref in box.reference):
                continue  # its reference moves with the nodes' times: rows at every point (`node_variable_mask`)
            for k, coord in enumerate(box.coords):
                if spec.rows.start <= coord < spec.rows.stop:
                    lo, hi = box.bounds_at(spec.times(nodes), k)
                    bounds[box.quantity][0][coord - spec.rows.start] = lo
                    bounds[box.quantity][1][coord - spec.rows.start] = hi
                    present.add(box.quantity)
        return spec.grid.node_bounds(tuple(bounds["q"]) if "q" in present else None,
                                     tuple(bounds["v"]) if "v" in present else None, nz)

    def _add_channels(self, variables: Variables) -> dict[ChannelId, Channel]:
        channels = {}
        for cid, spec in self._channel_specs().items():
            scale = TRUNK_SCALE if cid.is_trunk else SWING_SCALE
            lo, hi = self._channel_bounds(spec)
            sym = variables.add(str(cid), lo.shape, lo / scale[:, None], hi / scale[:, None],
                                self.guess.channels[cid] / scale[:, None])
            channels[cid] = Channel(cid, spec.grid, spec.rows, scale, sym)
        return channels

    # --- step 2: the motion at the constraint points ---------------------------------------

    def _assemble_function(self, phase: Phase) -> ca.Function:
        """SX map (trunk pose/rate/acc, swing q/v/a) → full (q, v, a) of one point, stance legs by IK."""
        trunk = [ca.SX.sym(n, 3) for n in ("pose", "pose_d", "pose_dd")]
        swing = [ca.SX.sym(n, 2) for n in ("swing_q", "swing_v", "swing_a")]
        q, v, a = assemble_phase(self.robot, phase, self.cfg.robot.knee_branch,
                                 tuple(ca.vertsplit(x) for x in trunk),
                                 tuple(ca.vertsplit(x) for x in swing) if phase.is_swing else None)
        return ca.Function(f"assemble_phase{phase.index}", [*trunk, *swing],
                           [ca.vertcat(*q), ca.vertcat(*v), ca.vertcat(*a)])

    def _trunk_at(self, times: np.ndarray) -> tuple:
        if self.free_trunk:
            return self.channels[ChannelId()].at(times)
        return tuple(ca.DM(x.T) for x in self.gait.paper_trunk_path(times))

    def _fractions(self, phase: Phase, cols: np.ndarray) -> np.ndarray:
        """The points' normalised times s ∈ [0, 1] in their phase."""
        return np.clip((self.grid.t[cols] - phase.start_s) / phase.duration_s, 0.0, 1.0)

    def _free_parts(self, variables: Variables) -> list[list]:
        """Per phase, the free parts of the motion at its points as expressions of x: [trunk pose, rate,
        acceleration (3, m) each; swing q, v, a (2, m) each, zeros in a transfer phase; forces (6, m) [N],
        zero rows for the swinging foot] — the point vector z of docs/optimisation.md, row by row."""
        weight = self.robot.weight_N
        parts = []
        for phase in self.gait.phases:
            cols = self.grid.cols(phase.index)
            times, m = self.grid.t[cols], cols.size
            if self.schedule.free_timing:  # channels on the phase's normalised time: Q, Q', Q''
                times = self._fractions(phase, cols)
                trunk = list(self.channels[ChannelId(phase.index, trunk=True)].at(times))
            else:
                trunk = list(self._trunk_at(times))
            swing = list(self.channels[ChannelId(phase.index)].at(times)) if phase.is_swing else [ca.DM.zeros(2, m)] * 3
            feet = []
            for i in range(3):
                if phase.swing_leg == i + 1:
                    feet.append(ca.DM.zeros(2, m))
                    continue
                init = self.guess.forces[cols, i, :].T / weight
                lam = variables.add(f"force_phase{phase.index}_foot{i + 1}", (2, m), -np.inf, np.inf, init)
                feet.append(weight * lam)
            extras = [self.schedule.extras(phase, self._fractions(phase, cols))] if self.schedule.free else []
            parts.append([*trunk, *swing, ca.vertcat(*feet), *extras])
        return parts

    @staticmethod
    def _stance_forces(phase: Phase, forces):
        """The force rows of the stance feet, structural zeros for the swinging foot."""
        zero = ca.DM.zeros(2, forces.shape[1])
        return ca.vertcat(*[zero if phase.swing_leg == i + 1 else forces[2 * i : 2 * i + 2, :] for i in range(3)])

    def _point_assembly(self, phase: Phase) -> ca.Function:
        """(z, feet) ↦ u at one point: z (21: trunk pose, rate, acceleration; swing q, v, a; forces), feet (6: the
        three footholds' x, y; the swing foot's unused) → u (33: q, v, a, f). The footholds are an input, so one
        function serves every phase that swings the same leg, in every config of the same robot and posture."""
        free = self.schedule
        z, feet = ca.SX.sym("z", N_Z + free.extra_rows), ca.SX.sym("feet", 6)
        extras = z[N_Z:]
        # free timing: the channels hold derivatives in the phase's normalised time, d/dt = (1/T) d/ds
        rate = 1.0 / extras[0] if free.free_timing else 1.0
        scale = (1.0, rate, rate * rate)
        trunk = tuple(ca.vertsplit(z[k:k + 3] * c) for k, c in zip((0, 3, 6), scale))
        swing = tuple(ca.vertsplit(z[k:k + 2] * c) for k, c in zip((9, 11, 13), scale)) if phase.is_swing else None
        # free footholds: the feet are variables, their rows of z (passed on into u); else the input
        used = extras[len(TIMING_ROWS) * free.free_timing:] if free.free_feet else feet
        q, v, a = assemble_phase(self.robot, phase, self.cfg.robot.knee_branch, trunk, swing,
                                 footholds_m=[(used[2 * i], used[2 * i + 1]) for i in range(3)])
        u = ca.vertcat(*q, *v, *a, self._stance_forces(phase, z[15:21]), extras)
        mode = "_timed" * free.free_timing + "_placed" * free.free_feet
        return ca.Function(f"u_swing{phase.swing_leg}{mode}", [z, feet], [u])

    def _assemble(self, parts: list[list]) -> tuple:
        """(q, v, a, forces), each (·, M), from the free parts of every phase (stance legs by IK)."""
        q_cols, v_cols, a_cols, f_cols = [], [], [], []
        for phase, (pose, pose_d, pose_dd, sq, sv, sa, forces) in zip(self.gait.phases, parts):
            q, v, a = self._assemble_function(phase).map(self.grid.cols(phase.index).size)(
                pose, pose_d, pose_dd, sq, sv, sa)
            q_cols.append(q)
            v_cols.append(v)
            a_cols.append(a)
            f_cols.append(forces)
        return tuple(ca.hcat(c) for c in (q_cols, v_cols, a_cols, f_cols))

    def _add_points(self, variables: Variables) -> Points:
        parts = self._free_parts(variables)
        m_total = self.grid.size
        if self.lifted:
            # the lifted route: the rows see free symbols U = (q, v, a, f) and T = τ_full at every point;
            # `lifted.py` evaluates z = B x + b, U = A(z) (the assembly, phase by phase) and T = τ_full(U)
            # and chains the derivatives
            zexpr = ca.vertcat(*[ca.hcat([ph[k] for ph in parts]) for k in range(len(parts[0]))])
            u_sym = self.sym.sym("U", N_U + self.schedule.extra_rows, m_total)
            q, v, a = u_sym[0:9, :], u_sym[9:18, :], u_sym[18:27, :]
            forces = ca.hcat([self._stance_forces(phase, u_sym[27:33, self.grid.cols(phase.index)])
                              for phase in self.gait.phases])
            tau_full = self.sym.sym("T", 9, m_total)
            ends = TrunkEnds(q[0:3, 0], v[0:3, 0], q[0:3, m_total - 1], v[0:3, m_total - 1])
            self.force_variables = zexpr[15:21, :]
            self.lift = Lift(zexpr=zexpr, u=u_sym, tau=tau_full,
                             phases=tuple((int(self.grid.cols(ph.index)[0]), int(self.grid.cols(ph.index).size),
                                           self._point_assembly(ph), np.ravel(ph.footholds_start_m))
                                          for ph in self.gait.phases))
        else:
            q, v, a, forces = self._assemble(parts)
            self.force_variables = forces
            tau_full = self.bridge.inverse_dynamics(m_total)(q, v, a, forces)
            trunk_ends = self._trunk_at(np.array([0.0, self.gait.cycle_s]))
            ends = TrunkEnds(trunk_ends[0][:, 0], trunk_ends[1][:, 0], trunk_ends[0][:, 1], trunk_ends[1][:, 1])
            self.lift = None
        phase_of = self.grid.phase
        return Points(
            t=self.grid.t, phase=phase_of,
            swing_leg=np.array([self.gait.phases[p].swing_leg for p in phase_of]),
            footholds=np.stack([self.gait.phases[p].footholds_end_m for p in phase_of]),
            q=q, v=v, a=a, tau_full=tau_full, forces=forces, ends=ends,
            weights_s=self.grid.weights, cycle_s=self.gait.cycle_s,
            nominal_duration_s=np.array([self.gait.phases[p].duration_s for p in phase_of]),
            **self._schedule_rows(u_sym if self.lifted else None),
        )

    def _schedule_rows(self, u_sym) -> dict:
        """The free schedule's rows of U as `Points` fields: time, cycle and duration, the feet."""
        out: dict = {}
        row = N_U
        if self.schedule.free_timing:
            out.update(duration=u_sym[row, :], time=u_sym[row + 1, :], cycle=u_sym[row + 2, :])
            row += len(TIMING_ROWS)
        if self.schedule.free_feet:
            out["feet"] = u_sym[row:row + 6, :]
        return out

    def _add_auxiliaries(self, variables: Variables, pts: Points) -> Points:
        """The per-point variables the enabled families declare (`ConstraintFamily.auxiliaries`), as `pts.aux`."""
        aux = {}
        for family in self.enabled:
            for a in family.auxiliaries(pts):
                if a.name in aux:
                    raise ValueError(f"auxiliary variables {a.name!r} declared twice")
                scale = np.asarray(a.scale, dtype=float)[:, None]
                sym = variables.add(a.name, (a.rows, a.cols.size), a.lower / scale, a.upper / scale, a.init / scale)
                spread = np.zeros((a.cols.size, pts.size))
                spread[np.arange(a.cols.size), a.cols] = 1.0
                aux[a.name] = ca.diag(ca.DM(scale.ravel())) @ sym @ sparse_dm(spread)
        return dataclasses.replace(pts, aux=aux) if aux else pts

    def node_variable_mask(self) -> np.ndarray:
        """(M, 9) bool: the coordinate is a channel's node variable at the point (its bound is a simple bound)."""
        mask = np.zeros((self.grid.size, 9), dtype=bool)
        for cid, ch in self.channels.items():
            in_span = np.ones(self.grid.size, bool) if cid.phase is None else self.grid.phase == cid.phase
            mask[np.ix_(in_span & self.grid.on_node, np.arange(ch.rows.start, ch.rows.stop))] = True
        if self.schedule.free_timing:  # a box whose reference moves with time has no simple bounds (`_channel_bounds`)
            for box in (box for family in self.enabled for box in family.boxes()):
                if any(ref is not None for ref in box.reference):
                    mask[:, list(box.coords)] = False
        return mask

    # --- step 3: constraints ---------------------------------------------------------------

    def _add_constraints(self, variables: Variables, rows: Rows) -> list[ConstraintBlock]:
        for ch in self.channels.values():  # collocation continuity: the defects of the scheme
            for d in ch.grid.continuity():
                n = d.shape[1] * ch.scale.size
                rows.add(ca.vec(ch.sym @ sparse_dm(d)), np.zeros(n), np.zeros(n))
        self._add_schedule_rows(rows)
        skip = self.node_variable_mask()
        blocks = []
        self.block_rows: list[slice | None] = []  # where each block's rows are in g (None: relaxed rows)
        for family in self.enabled:
            for block in family.all_blocks(self.points, skip):
                blocks.append(block)
                row = block.expr / ca.DM(block.scale)
                lo, hi = block.lower / block.scale, block.upper / block.scale
                if self.relaxation is None or family.hard or block.hard:
                    self.block_rows.append(slice(rows.size, rows.size + block.size))
                    rows.add(row, lo, hi)
                else:
                    self.block_rows.append(None)
                    self.relaxation.relax(block, row, lo, hi, variables, rows)
        return blocks

    def _add_schedule_rows(self, rows: Rows) -> None:
        """With free timing: the trunk's physical pose, rate and acceleration continuous across each phase switch
        (the phases' channels run on their own normalised times; their rates meet through u), and the cycle's
        sum (`schedule.py`)."""
        if not self.schedule.free_timing:
            return
        u, scale = self.lift.u, np.concatenate([TRUNK_SCALE] * 3)
        for phase in self.gait.phases[:-1]:
            last, first = self.grid.cols(phase.index)[-1], self.grid.cols(phase.index + 1)[0]
            trunk = np.r_[0:3, 9:12, 18:21]  # pose, rate, acceleration in u
            rows.add((u[trunk.tolist(), last] - u[trunk.tolist(), first]) / ca.DM(scale), np.zeros(9), np.zeros(9))
        first = rows.size
        for expr, lo, hi in self.schedule.rows():
            rows.add(expr, lo, hi)
        self.schedule_rows = slice(first, rows.size)  # the cycle's row, for its multiplier

    # --- step 4: objective -----------------------------------------------------------------

    def _add_objective(self, variables: Variables, rows: Rows) -> ca.MX:
        weights = self.cfg.ocp.weights
        extra = CostRows()
        self.terms: dict[str, ca.MX] = {}
        for term in cost_terms(self.robot.tau_max, self.gait.stride_m):
            if getattr(weights, term.name) > 0:
                self.terms[term.name] = term.build(self.points, self.points.quadrature(), variables.add, extra)
        for expr, lo, hi in zip(extra.expr, extra.lower, extra.upper):
            rows.add(expr, lo, hi)
        self._cost_starts = list(extra.starts)
        return sum((self.params.add(f"weight.{name}", getattr(weights, name)) * term
                    for name, term in self.terms.items()), self.sym(0))

    def _finish(self, variables: Variables, rows: Rows, objective: ca.MX,
                stage: Callable[[str], None] = lambda _what: None) -> None:
        self.x = variables.vector()
        self.lbx, self.ubx, self.x0 = variables.arrays()
        self.g = ca.vertcat(*rows.expr)
        self.lbg, self.ubg = np.concatenate(rows.lower), np.concatenate(rows.upper)
        scale = self.params.add("objective_scale", 1.0)  # set below: 1 / objective at the warm start
        self.f = objective * scale
        if self.relaxation is not None:
            self.f = self.relaxation.objective(self.f)
        self.p = self.params.vector()
        self.nlp = None
        if self.lifted:
            self.nlp = LiftedNlp(self.x, self.lift, self.f, self.g, self.p, self.bridge.point_model(),
                                 self.bridge.stats, progress=lambda what: stage(f"lifted route: {what}"))
        self._objective_raw = objective
        self._value_functions: dict[str, ca.Function] = {}
        self._solvers: dict[tuple, tuple] = {}
        offsets = np.cumsum([0, *(int(sym.numel()) for sym in variables.syms)])
        # variables that start at a value of the start's motion: the energy's epigraph, the elastic slacks (these
        # read the other variables' starts, so they are set after them)
        starts = [*self._cost_starts, *(getattr(self.relaxation, "starts", None) or ())]
        for var, value in starts:
            k = next(k for k, sym in enumerate(variables.syms) if sym is var)
            self.x0[offsets[k]:offsets[k + 1]] = self.values(self.x0, value, self.params.array())[0].ravel(order="F")
        self.p0 = self._scaled(self.params.array())
        self.objective_scale = float(self.p0[-1])
        self._term_exprs = ca.vertcat(*self.terms.values())
        stage("objective scaled at the initial guess")

    def _scaled(self, p: np.ndarray) -> np.ndarray:
        """p with its last entry, the objective's scale, set to 1 / (objective at the warm start)."""
        p = p.copy()
        p[-1] = 1.0
        raw = float(self.values(self.x0, self._objective_raw, p, key="objective")[0].item())
        p[-1] = 1.0 / raw if raw > 0 else 1.0
        return p

    # --- the same NLP for another config -------------------------------------------------------

    @staticmethod
    def shape_key(cfg: Config) -> str:
        """What decides the NLP's structure and constants: the config without the values that are NLP
        parameters (the weights' values, the ZMP margin) or that only concern outputs and IPOPT's options."""
        weights = cfg.ocp.weights
        flags = dataclasses.replace(weights, **{f.name: float(getattr(weights, f.name) > 0)
                                                for f in dataclasses.fields(weights)})
        ocp = dataclasses.replace(cfg.ocp, weights=flags, ipopt={}, limit_resolves=0)
        neutral = dataclasses.replace(cfg, ocp=ocp, stability=dataclasses.replace(cfg.stability, zmp_margin_m=0.0),
                                      experiment=type(cfg.experiment)(), output=type(cfg.output)(), source="")
        return repr(neutral)

    def parameter_values(self, cfg: Config) -> np.ndarray:
        """The NLP parameters of `cfg` (same shape as this problem's config): its weights, margins, and scale."""
        if self.shape_key(cfg) != self.shape_key(self.cfg):
            raise ValueError("parameter_values: the config has another NLP shape; build a new GaitOcp")
        catalogue = tuple(type(f) for f in self.families)
        families = {f.name: f for f in build_families(cfg, self.robot, self.gait, catalogue)}
        values = []
        for name in self.params.names:
            group, _, field_name = name.partition(".")
            if group == "weight":
                values.append(getattr(cfg.ocp.weights, field_name))
            elif group == "objective_scale":
                values.append(1.0)
            else:
                values.append(getattr(families[group], field_name))
        return self._scaled(np.array(values, dtype=float))

    def with_config(self, cfg: Config) -> GaitOcp:
        """This problem for another config of the same shape (`shape_key`): the built NLP and its solvers are
        shared, only the parameter values, the families' numbers (for verification) and IPOPT's options change."""
        p0 = self.parameter_values(cfg)
        other = copy.copy(self)
        other.cfg = cfg
        other.families = build_families(cfg, self.robot, self.gait, tuple(type(f) for f in self.families))
        other.p0 = p0
        other.objective_scale = float(p0[-1])
        return other

    def with_rows_moved_in(self, amounts: dict[str, float]) -> GaitOcp:
        """A copy whose bounds of the named families are moved inwards by `amounts[family]` (in the family's
        unit; for families whose rows bound the physical value itself: joint, velocity and torque limits, the
        trunk box): their rows at the points and the node variables they bound. Bounds only: the same NLP and
        solvers, so a warm start re-solves it at once."""
        other = copy.copy(self)
        other.lbg, other.ubg = self.lbg.copy(), self.ubg.copy()
        for block, rows in zip(self.blocks, self.block_rows):
            amount = amounts.get(block.family, 0.0)
            if amount <= 0 or rows is None:
                continue
            step = amount / block.scale
            other.lbg[rows] = np.where(np.isfinite(self.lbg[rows]), self.lbg[rows] + step, self.lbg[rows])
            other.ubg[rows] = np.where(np.isfinite(self.ubg[rows]), self.ubg[rows] - step, self.ubg[rows])
        # the same families bound the channels' node variables (at the exact limit): move those too, or a limit
        # crossed just beside a node would stay crossed
        boxes = [dataclasses.replace(box, lower=tuple(v + amounts.get(f.name, 0.0) for v in box.lower),
                                     upper=tuple(v - amounts.get(f.name, 0.0) for v in box.upper))
                 for f in self.enabled for box in f.boxes()]
        other.lbx, other.ubx = self.node_bounds(boxes)
        return other

    def node_bounds(self, boxes: list[Box]) -> tuple[np.ndarray, np.ndarray]:
        """(lbx, ubx) of the NLP with the channels' node bounds made from `boxes` (scaled), the rest as built."""
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        specs, start = self._channel_specs(), 0
        for cid, channel in self.channels.items():  # the channels are the first variables, in this order
            lo, hi = self._channel_bounds(specs[cid], boxes)
            stop = start + lo.size
            lbx[start:stop] = (lo / channel.scale[:, None]).ravel(order="F")
            ubx[start:stop] = (hi / channel.scale[:, None]).ravel(order="F")
            start = stop
        return lbx, ubx

    def with_bounds(self, lbx: np.ndarray, ubx: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> GaitOcp:
        """A copy with other variable and row bounds: the same NLP and solvers (a warm start re-solves it)."""
        other = copy.copy(self)
        other.lbx, other.ubx, other.lbg, other.ubg = lbx, ubx, lbg, ubg
        return other

    # --- solving ----------------------------------------------------------------------------

    def ipopt_options(self, warm: bool = False) -> dict:
        """The package's IPOPT defaults, then the warm-start ones (`warm`) or, from a neighbour's optimum
        (`near_optimum`), the small barrier, then the config's `[ocp.ipopt]`."""
        opts = dict(DEFAULT_IPOPT)
        if self.cfg.ocp.hessian == "limited-memory":
            opts["hessian_approximation"] = "limited-memory"
        if self.schedule.free:  # FREE_SCHEDULE_IPOPT: fewer iterations with free durations or footholds
            opts.update(FREE_SCHEDULE_IPOPT)
        if warm:
            opts.update(WARM_START_IPOPT)
        elif self.near_optimum:
            opts.update(NEAR_OPTIMUM_IPOPT)
        opts.update(self.cfg.ocp.ipopt)
        return opts

    def build_solver(self, warm: bool = False) -> float:
        """Build the IPOPT solver that `solve` (with a warm start or not) will use, once; returns the seconds it
        took (0 when it was already built)."""
        if self.cfg.ocp.route == "fatrop":
            return build_stagewise(self)
        options = self.ipopt_options(warm)
        if repr(sorted(options.items())) in self._solvers:
            return 0.0
        start = time.perf_counter()
        self._solver(options)
        return time.perf_counter() - start

    def watchdog_rule(self) -> WatchdogRule:
        """When IPOPT is stopped early (`watchdog.py`): `ocp.stall_iterations`, `FREE_SCHEDULE_STALL_FACTOR` times
        that with free durations or footholds, and `ocp.divergence_factor`."""
        window = self.cfg.ocp.stall_iterations * (FREE_SCHEDULE_STALL_FACTOR if self.schedule.free else 1)
        return WatchdogRule(window, self.cfg.ocp.divergence_factor)

    def _solver(self, options: dict) -> tuple:
        """nlpsol for these IPOPT options, built once and kept (with the callbacks it must outlive). Every solver
        has the iteration hook: the watchdog watches every solve."""
        key = repr(sorted(options.items()))
        if key not in self._solvers:
            hook = IterationHook(self.x.numel(), self.g.numel(), self.p0.size)
            solver_options = {"ipopt": options, "error_on_fail": False, "print_time": options["print_level"] > 0,
                              "iteration_callback": hook}
            functions = None
            if self.lifted:
                functions = nlp_functions(self.nlp, self.p0.size)
                solver_options.update({k: functions[k] for k in ("grad_f", "jac_g", "hess_lag")})
                # the multipliers come from IPOPT itself: CasADi would otherwise differentiate the NLP callback
                solver_options.update({"calc_lam_p": False, "calc_lam_x": False, "no_nlp_grad": True})
                solver = ca.nlpsol("gait_ocp", "ipopt", functions["fg"], solver_options)
            else:
                solver = ca.nlpsol("gait_ocp", "ipopt", {"x": self.x, "p": self.p, "f": self.f, "g": self.g},
                                   solver_options)
            self._solvers[key] = (solver, hook, functions)
        return self._solvers[key]

    def solve(self, warm: OcpResult | None = None, progress: Callable[[Iteration], None] | None = None,
              should_stop: Callable[[], bool] | None = None) -> OcpResult:
        """Solve with IPOPT from the warm start of the problem, or from `warm` (a result of the same NLP shape:
        its primal and dual values, IPOPT's warm-start options). `progress` is called at every iteration;
        when `should_stop()` returns True IPOPT stops (status User_Requested_Stop). Ctrl-C ends IPOPT at once and
        raises KeyboardInterrupt here (`SigintDuringSolve`), never a result. The solver is built on the
        first call and reused by the next ones (also by `with_config` copies)."""
        if self.cfg.ocp.route == "fatrop":
            with SigintDuringSolve():
                return solve_stagewise(self, warm)
        options = self.ipopt_options(warm=warm is not None)
        start_args = {"x0": self.x0}
        if warm is not None:
            if warm.x.size != self.x.numel() or warm.lam_g is None or warm.lam_g.size != self.g.numel():
                raise ValueError("warm start: the previous solution has another NLP shape")
            start_args = {"x0": warm.x, "lam_x0": warm.lam_x, "lam_g0": warm.lam_g}
        solver, hook, _ = self._solver(options)
        watchdog = self.watchdog_rule().watch()
        hook.start((self.lbg, self.ubg), progress, should_stop, watchdog)
        self.bridge.stats.reset()
        start = time.perf_counter()
        with SigintDuringSolve():
            sol = solver(lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg, p=self.p0, **start_args)
        elapsed = time.perf_counter() - start
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        x = np.array(sol["x"]).ravel()
        success = status in SUCCESS
        return OcpResult(
            status=status,
            success=success,
            iterations=int(stats.get("iter_count", -1)),
            solve_time_s=elapsed,
            bridge_time_s=self.bridge.stats.total_seconds,
            cost_terms=self.cost_terms(x),
            objective=float(sol["f"]),
            x=x,
            worst_violation=self.violations(x),
            start=self.guess.source if warm is None else "previous solution",
            lam_x=np.array(sol["lam_x"]).ravel(),
            lam_g=np.array(sol["lam_g"]).ravel(),
            watchdog="" if success else watchdog.reason,
            row_violation=self.row_violation(x),
        )

    def row_violation(self, x: np.ndarray) -> float:
        """Largest violation of a row's bounds at x, in the scaled rows IPOPT sees (the iteration lines' figure)."""
        if not self.g.numel():
            return 0.0
        g = self.values(x, self.g, key="rows")[0].ravel()
        return float(max(np.max(np.maximum(self.lbg - g, g - self.ubg)), 0.0))

    def cost_terms(self, x: np.ndarray) -> dict[str, float]:
        values = self.values(x, self._term_exprs, key="terms")[0].ravel()
        return {name: float(v) for name, v in zip(self.terms, values)}

    def block_values(self, x: np.ndarray) -> list[np.ndarray]:
        if not self.blocks:
            return []
        return [v.ravel() for v in self.values(x, [b.expr for b in self.blocks], key="blocks")]

    def violations(self, x: np.ndarray) -> dict[str, float]:
        """Largest physical bound violation per family at the constraint points (0 when satisfied)."""
        worst: dict[str, float] = {}
        for block, value in zip(self.blocks, self.block_values(x)):
            worst[block.family] = max(worst.get(block.family, 0.0), float(np.max(block.excess(value), initial=0.0)),
                                      0.0)
        return worst

    def values(self, x: np.ndarray, expr, p: np.ndarray | None = None, key: str | None = None) -> list[np.ndarray]:
        """Numeric values of expressions of the NLP (of x, the parameters, and on the lifted route of the point
        motions U and torques T, which are evaluated at x) at x. `key` keeps the function for the next call."""
        exprs = expr if isinstance(expr, list) else [expr]
        p = self.p0 if p is None else p
        fn = self._value_functions.get(key) if key is not None else None
        if fn is None:
            inputs = [self.x, self.p]
            if self.lifted:
                inputs = [self.x, ca.vec(self.lift.u), ca.vec(self.lift.tau), self.p]
            fn = ca.Function("values", inputs, exprs)
            if key is not None:
                self._value_functions[key] = fn
        if not self.lifted:
            out = fn(x, p)
        else:
            state = self.nlp.state(x, p)
            out = fn(x, state.u.ravel(), state.tau.ravel(), p)
        out = out if isinstance(out, (list, tuple)) else [out]
        return [np.array(v) for v in out]

    # --- the solution as a trajectory -------------------------------------------------------

    def channel_values(self, x: np.ndarray) -> dict[ChannelId, np.ndarray]:
        """Physical (nz, n_cols) matrix of every channel at the decision vector x."""
        return dict(zip(self.channels, self.values(x, [ch.phys for ch in self.channels.values()])))

    def chosen_gait(self, x: np.ndarray) -> Gait:
        """The schedule of the solution x: the gait itself, or with free timing and footholds their values at x."""
        if not self.schedule.free:
            return self.gait
        return self.schedule.chosen(lambda expr: self.values(x, expr)[0])

    def trajectory(self, x: np.ndarray, t: np.ndarray) -> Trajectory:
        """The motion at times t (of the solution's schedule, `chosen_gait`), interpolated exactly as the
        transcription defines it (`resample.py`)."""
        return resampled(self, x, t)
