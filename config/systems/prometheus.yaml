# Prometheus (Spaceport America Cup 2022) under its drogue, then its main: one system per steady
# phase for `parachute-ros estimate bags/prometheus_telemetrum --system prometheus`.
name: prometheus
phases:
  drogue: prometheus_drogue
  main: prometheus_main
