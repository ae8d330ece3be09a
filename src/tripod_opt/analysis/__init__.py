"""Analysis of a given motion: torques and contact forces (`dynamics`), the ZMP on the support line
(`stability`), the figures of merit of one gait (`metrics`), servo sizing (`servo`) and the grip on the
wall (`grip/`, a package of its own: its face says where to start reading)."""
