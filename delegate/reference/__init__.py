"""Physically based reference renders (Mitsuba 3) of hdJade snapshots, and image metrics.

``mitsuba_export`` turns a SceneSnapshot + camera into a Mitsuba scene description (pure
data, no Mitsuba import); ``render`` runs it with an on-disk cache and a noise estimate;
``metrics`` compares our frames with references. The protocol: docs/accuracy.md.
"""
