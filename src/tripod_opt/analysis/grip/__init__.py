"""Will it stay on the wall? Adhesion, friction and pad moments at every stance foot.

The in-plane analysis (`dynamics`, `stability`) treats the robot as a planar
mechanism whose feet take any in-plane force. But the trunk and legs move in
the plane z = h above the wall (h = 0.05 m, the paper's Sec. 4 "body height"; the URDF's foot
pins drop h to the wall), so gravity and the in-plane inertial forces have a
moment about in-plane axes of the wall. Only the feet's normal forces and the
moments of their pads can hold it. This package computes, for a planned motion:

1. the robot's 3-D gravito-inertial wrench in the wall frame (Pinocchio);
2. per sample, the distribution of that wrench over the stance feet that
   needs the least adhesion (a linear programme);
3. per gait and per foot, the required pull, the utilisation of adhesion and
   friction, the centre-of-pressure margin in the pad and the least adhesion
   that makes the gait feasible, for the configured pad and for point feet.

The wall frame W (every module): the wall is the plane z = 0; x horizontal (right), y vertical
(up), z out of the wall towards the robot; gravity g = (0, −9.81, 0) m/s². The bodies move in
z = h, the feet touch the wall at z = 0. Out of the plane the robot is quasi-static: no motion
along z, no rotation about x or y. All SI.

Where to start reading, in the order the data flows:

- `contact`: the per-foot wrench w = (f_n, f_tx, f_ty, m_x, m_y), its admissible set (adhesion,
  friction, pad) as linear rows (`contact_rows`, `ContactRows`, the inscribed polygons) and the
  wall's total wrench (`wrench_balance_rows`). The optimiser's `grip` family reuses these rows.
- `wrench`: the gravito-inertial wrench (F, M_O) of every sample from Pinocchio.
- `lp`: one sample's problem (`GripSample`) and its answer (`Distribution`): the least-adhesion
  distribution by four lexicographic LPs, `least_adhesion` (the reference), and the same LPs of
  many samples stacked into one sparse LP per stage, `least_adhesions_lp`.
- `closed_forms`: `least_adhesions`, every sample at once: two and three stance feet in closed
  form, the stacked LP for the rest (docs/grip.md "Every sample at once").
- `utilisation`: required / available per foot: adhesion, friction, centre of pressure.
- `gait`: the grip of one sampled gait (`analyse_grip`, `GripAnalysis`) and the least adhesion
  that holds each sample with any shear (`least_adhesion_to_hold`, the verification's check).
- `summary`: the gait's `grip` entry in summary.json (`grip_entry`, `grip_summary`) and the
  report.md section (`grip_markdown`).
"""
