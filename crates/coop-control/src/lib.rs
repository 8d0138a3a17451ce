//! coop-control.
