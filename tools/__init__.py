"""Developer tools of the segue checkout (not shipped with the package): ``python -m tools.gen_docs``."""
