"""Signal analysis of rig and simulated data: plain functions on arrays with explicit rates (SI)."""
