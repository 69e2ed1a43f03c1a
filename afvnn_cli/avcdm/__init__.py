"""AVCDM: the collision detection mechanism on top of AFVNN (Eq. 8-17)."""
