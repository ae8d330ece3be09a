"""Analysis of a given motion: torques and contact forces (`dynamics`), the ZMP on the support line
(`stability`) and the figures of merit of one gait (`metrics`)."""
