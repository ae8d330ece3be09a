"""What a run writes: the results folder (`results`), `report.md` (`report`), the figures (`plots`,
`simulation_figure`, sharing `drawing`) and the GIF (`animation`). A leaf: nothing in the package imports it
but the experiment runner."""
