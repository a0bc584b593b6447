//! bridgerecon-recon: the reconstruction pipeline.
