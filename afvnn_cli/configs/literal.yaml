# The equations exactly as printed, where the working defaults (table1.yaml) differ.
# For comparison only: docs/model.md shows that this reading raises no alarm on any
# approaching stimulus or real collision clip.
correlator_sign: 1
lobula_input: difference
direction_sign: 1
direction_input: difference
