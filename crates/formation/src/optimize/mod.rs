//! Formation optimization (§3.6).
