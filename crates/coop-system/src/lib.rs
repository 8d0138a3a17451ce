//! coop-system.
