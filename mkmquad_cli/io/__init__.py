"""Readers and writers: BVH, track tables, S4D. They read, validate and write; nothing else."""
