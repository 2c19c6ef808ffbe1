"""The `mirosot` console script: one entry point, each package registers its own verbs."""
