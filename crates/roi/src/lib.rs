//! bridgerecon-roi (in progress)
