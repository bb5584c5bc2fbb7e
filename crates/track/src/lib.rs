//! voltrack-track (in progress)
