"""The published aircraft models rebuilt in numpy, the oracles the JSBSim models are checked
against (tests and docs/*.py only): `book`, Beard & McLain's (2012) Aerosonde; `x8_reference`,
Gryte et al.'s (2018) Skywalker X8; `rigid_body`, the equations and the trim both share."""
