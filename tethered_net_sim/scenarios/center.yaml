# One tether attached to the centre of the net.
# All other parameters take their defaults; double.yaml lists and explains them.
name: center
configuration: center

simulation:
  # 2 substeps, not 1 (single and double keep 1). When the main leg snaps taut the tether
  # solve's stability limit T* = m l / (3 h^2) matters: 58 N at 1 substep, 232 N at 2. At 1
  # substep 4 of 9 launches 1e-9 apart took tension spikes of 330-945 N and ran the free drum
  # up to 40-90 m/s; at 2 substeps none passed 10 N (README: deployment, ensembles).
  substeps: 2
