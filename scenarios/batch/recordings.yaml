# Every recording in the repository through scenarios/batch/standing.yaml:
#   mcret batch scenarios/batch/standing.yaml scenarios/batch/recordings.yaml --out runs/batch --backend kinematic
# Paths are relative to this file; `overrides` are merged into the template for that motion.
items:
  - motion: ../motions/cmu/14_10.bvh
  - motion: ../motions/cmu/14_36.bvh
  - motion: ../motions/cmu/79_09.bvh
  - motion: ../motions/cmu/82_17.bvh
  - motion: ../motions/table.bvh          # Xsens BVH export: centimetres, y up
    name: table_bvh
    overrides: {motion: {units: cm}}
  - motion: ../motions/hands_free.bvh
    name: hands_free_bvh
    overrides: {motion: {units: cm}}
  - motion: ../motions/table.mvnx         # Xsens MVNX: metres, z up (no BVH fields)
    name: table_mvnx
    overrides: {motion: {units: null, up: null}}
  - motion: ../motions/hands_free.mvnx
    name: hands_free_mvnx
    overrides: {motion: {units: null, up: null}}
