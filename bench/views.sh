# The paper's setup on derived/sierra_4096.tif, read from bench/views.txt
# (the one list of its views, which the C benchmarks embed too): `scale`, its
# --sx --sy --sz options, and `view[NAME]`, each camera's --eye --at --fov
# options, and `view_names`, the views in the file's order. Sourced by
# bench/paper.sh, bench/peers.sh and scripts/device-suite.sh, so that every
# run of "the paper's frames" renders the same ones. TB_VIEWS_FILE reads
# another file of that format instead (bench/randviews.py writes one).
# shellcheck shell=bash disable=SC2034
scale=""
declare -A view
view_names=() # in the file's order
# The file sits beside this one whoever sources it and from wherever.
tb_file=${TB_VIEWS_FILE:-$(dirname "${BASH_SOURCE[0]}")/views.txt}
while read -r tb_name tb_opts; do
    case $tb_name in
        "" | "#"*) ;;
        scale) scale=$tb_opts ;;
        *) view[$tb_name]=$tb_opts; view_names+=("$tb_name") ;;
    esac
done < "$tb_file"
unset tb_name tb_opts
if [ -z "$scale" ] || [ "${#view[@]}" -eq 0 ]; then
    echo "bench/views.sh: no scale line or no view in $tb_file" >&2
    unset tb_file
    return 1
fi
unset tb_file
