# NCSU rocket 'jackpot' flight 3 (17.05 kg): one system per steady phase (`parachute-ros estimate --system firm_jackpot3` estimates each
# phase the log's phases give with its own system; core/evaluation/phases.py). The phase systems are files
# of config/systems.
name: firm_jackpot3
phases:
  drogue: firm_jackpot3_drogue
  main: firm_jackpot3_main
