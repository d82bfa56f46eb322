//! The SAO passes as WGSL compute shaders on wgpu. Not built yet: see the "GPU" issue.
