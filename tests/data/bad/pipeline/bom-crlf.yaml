larmor: 1
name: dipole-only
stages:
  dipole:
    use: fieldmodels.dipole
outputs: [dipole.model]
