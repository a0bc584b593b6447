//! bridgerecon-export (in progress)
