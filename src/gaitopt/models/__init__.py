"""Robot descriptions and their dynamics (no phases, no gait)."""
