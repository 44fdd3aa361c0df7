"""Diagnosis of the sim-to-real gap (docs/reference/gap-method.md): features and scatter,
where the gap lies, which registered effect explains it, how far it shrinks on held-out
data, and twin experiments that check all of it on data whose effect is withheld."""
