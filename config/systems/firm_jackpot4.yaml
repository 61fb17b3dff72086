# NCSU rocket 'jackpot' flight 4 (16.60 kg): one system per steady phase (`parachute-ros estimate --system firm_jackpot4` estimates each
# phase the log's phases give with its own system; core/evaluation/phases.py). The phase systems are files
# of config/systems.
name: firm_jackpot4
phases:
  drogue: firm_jackpot4_drogue
  main: firm_jackpot4_main
