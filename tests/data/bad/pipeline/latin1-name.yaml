larmor: 1
name: dipôle
stages:
  dipole:
    use: fieldmodels.dipole
outputs: [dipole.model]
