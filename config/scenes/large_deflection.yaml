# Large deflections: the geometrically exact (elastica) beam on the hub, for tip
# deflections up to the validity limit, where the linear beam's foreshortening and
# exact section rotation are missing (docs/numerics.md, "Large deflections").
# It contains centrifugal stiffening; method hermite only.
name: large_deflection
beam_file: ../beam_thesis.yaml
drive: velocity
effects:
  flexure: true
  centrifugal_stiffening: true
  large_deflection: true
