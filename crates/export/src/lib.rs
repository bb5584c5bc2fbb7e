//! voltrack-export (in progress)
