//! coop-sim.
