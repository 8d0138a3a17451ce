//! coop-log.
