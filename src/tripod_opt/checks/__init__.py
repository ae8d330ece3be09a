"""Independent checks of a planned gait: fine-grid verification of every constraint family (`verify`),
the infeasibility diagnosis (`diagnose`) and the forward simulation of the planned torques (`simulate`)."""
