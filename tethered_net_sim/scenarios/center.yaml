# One tether attached to the centre of the net.
# All other parameters take their defaults; double.yaml lists and explains them.
name: center
configuration: center
