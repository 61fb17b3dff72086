# NCSU subscale rocket 'government work 1' (4.67 kg): one system per steady phase (`parachute-ros estimate --system firm_subscale` estimates each
# phase the log's phases give with its own system; core/evaluation/phases.py). The phase systems are files
# of config/systems.
name: firm_subscale
phases:
  drogue: firm_subscale_drogue
  main: firm_subscale_main
