//! Scenes, ray-cast depth, ray-traced ground-truth obscurance and image metrics for `sao`. Not built yet: see the "Scenes and truth" issue.
