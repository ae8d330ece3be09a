"""Experiment configuration: TOML → frozen dataclasses, validated before any work.

Every section is a frozen dataclass whose defaults are the paper's study (docs/model.md); each field's
docstring is its entry in docs/configuration.md (rendered by `tripod_opt.configdoc`). Unknown or missing keys,
wrong types and out-of-range values raise `ConfigError` with the dotted name of the field and the reason, so the
CLI can stop with one line before anything is computed or written. The numeric ranges and the allowed words
live in two tables, `BOUNDS` and `CHOICES`, which both the checks and the reference read.

Where to start reading, in the order a file is read:

- `load`: `load_config` and `parse_config`, TOML → dataclasses (unknown, missing and mistyped keys), then
  `validate`; `replace_section` for tests and benchmarks.
- `sections`: the root `Config` and the run's sections (experiment, robot, gait and its phases, baseline,
  stability, reach, output); `ocp_sections` the OCP's tables (`[ocp]` and its trunk, timing, footholds,
  constraints, weights); `hardware_sections` the grip and the servo; `execution_sections` the execution and
  its robustness Monte Carlo.
- `rules`: the ranges and words (`Bound`, `BOUNDS`, `CHOICES`, `RULES`), `SECTIONS` (dataclass → dotted table
  name) and `check_table`.
- `validation`: `validate` and the checks in code of their own (shapes, sums, consistency between sections);
  `ipopt_options` checks `[ocp.ipopt]` against IPOPT itself.
- `errors`: `ConfigError`, and `fmt`/`fixed`, how messages print values.

This face re-exports nothing: import each name from the module it lives in.
"""
