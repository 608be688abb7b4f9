# One tether attached to the centre of the net.
# All other parameters take their defaults; double.yaml lists and explains them.
name: center
configuration: center

simulation:
  # 8 passes, not 2, in which the tension-only tether solve may take slack groups back in.
  # When the paid-out main leg goes taut again (about 19 s), a wave makes many groups taut
  # within one step; with 2 passes the solve left them stretched, alternate spans ended up
  # over-stretched and slack, and in 4 of 9 launches 1e-9 apart that grew to 330-945 N and
  # ran the free drum up to 40-90 m/s. With 4 or 8 passes none of the nine passed 4.3 N
  # or 4.3 m/s, at no extra cost (README: deployment, ensembles).
  tension_add_rounds: 8
