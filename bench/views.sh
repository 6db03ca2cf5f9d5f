# The paper's setup on derived/sierra_4096.tif: its scales and the three
# cameras of bench/paper.sh, sourced by it and by scripts/device-suite.sh so
# that every run of "the paper's frames" renders the same ones.
# shellcheck shell=bash disable=SC2034
scale="--sx 73.4 --sy 92.6 --sz 1"
declare -A view
view[low]="--eye 230000,8000,5000 --at 140000,200000,3000 --fov 60"
view[ground]="--eye 180000,120000,2850 --at 130000,250000,2700 --fov 60"
view[high]="--eye 150000,-120000,160000 --at 150000,190000,1500 --fov 50"
