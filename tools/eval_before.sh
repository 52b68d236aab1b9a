#!/bin/sh
# The revision before the curved objects came in (1ccb7c7: the paper's removal rule, "no eta partner and phi ->
# removed") built with the evaluation's simulation files (b7f9889: curved objects, the consumer
# camera, false removals counted), run over the five scenes x 10 seeds with both sensors, its final
# worlds saved for `facet eval --against`. About 4 minutes to build on two cores, 1 minute to run.
#
#   tools/eval_before.sh [DIR]      (default /tmp/facet-before; needs the git history)
#   build/release/bin/facet eval --seeds 10 --recognizer facet --sensor n10 --against DIR/worlds_n10 --out /tmp/e
#   build/release/bin/facet eval --seeds 10 --recognizer facet --sensor consumer --against DIR/worlds_consumer --out /tmp/e
#
# The old code cannot save its worlds; a three-line patch (below) makes it write them where
# FACET_SAVE_WORLDS points, under the names facet eval --save-worlds uses.
set -eu
dir=${1:-/tmp/facet-before}
repo=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
mkdir -p "$dir"
if [ ! -d "$dir/src" ]; then
  git -C "$repo" worktree add --detach "$dir/src" 1ccb7c7
  git -C "$dir/src" checkout b7f9889 -- src/sim include/facet/sim data calib/sim_n10.json calib/sim_consumer.json
  python3 - "$dir/src/src/sim/run.cpp" <<'PY'
import sys
p = sys.argv[1]
s = open(p).read()
old = "      e.comparison = compare(dyn, stat, runner.database(), runner.params().change.eta);\n"
assert old in s, "the filing revision's evaluate() is not where this patch expects it"
save = ('      if (const char* d = std::getenv("FACET_SAVE_WORLDS")) {\n'
        '        brep::save(dyn.world, fmt::format("{}/{}_seed{}_dynamic.json", d, scene.name, seed));\n'
        '        brep::save(stat.world, fmt::format("{}/{}_seed{}_static.json", d, scene.name, seed));\n'
        '      }\n')
s = "#include <cstdlib>\n#include <facet/brep/io.hpp>\n" + s.replace(old, old + save)
open(p, "w").write(s)
PY
fi
cmake -S "$dir/src" -B "$dir/build" -DCMAKE_BUILD_TYPE=Release -DFACET_BUILD_TESTS=OFF -DFACET_BUILD_BENCH=OFF > "$dir/configure.log"
cmake --build "$dir/build" -j2 --target facet_cli > "$dir/build.log"
# The filing revision has no --sensor: the consumer camera is a calib folder whose sim_n10.json is it.
rm -rf "$dir/calib_consumer" && cp -r "$dir/src/calib" "$dir/calib_consumer"
cp "$dir/src/calib/sim_consumer.json" "$dir/calib_consumer/sim_n10.json"
for sensor in n10 consumer; do
  calib="$dir/src/calib"
  [ "$sensor" = consumer ] && calib="$dir/calib_consumer"
  mkdir -p "$dir/worlds_$sensor"
  (cd "$dir/src" && FACET_SAVE_WORLDS="$dir/worlds_$sensor" "$dir/build/bin/facet" eval --seeds 10 --calib "$calib" \
     --out "$dir/eval_$sensor" > "$dir/eval_$sensor.log")
  echo "$sensor: $(grep -E '^(left after|missing faces|false removals)' "$dir/eval_$sensor.log" | tr -s ' ' | tr '\n' ';')"
done
echo "worlds under $dir/worlds_n10 and $dir/worlds_consumer"
