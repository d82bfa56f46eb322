//! Depth-file formats (EXR, PFM, PNG16, NPY): bounded, checked decoders and encoders.
