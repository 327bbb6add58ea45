"""The real-time engine of MKM-quad, run offline (docs/engine.md): synchronization of motions
and gait transitions (`sync`)."""
