# Thin entry points. `make demo` and `make test` install what is missing, configure, build and run.
# PRESET picks the CMake preset: release, ci = release with -Werror, sanitize = clang with ASan + UBSan
# + LeakSanitizer, fuzz = sanitize with libFuzzer's coverage and the fuzz targets (make fuzz).
PRESET ?= release
JOBS   ?= $(shell nproc)

# Debian 12 packages the project needs to build, test and benchmark: the library's, then the Python
# module's (pybind11, NumPy, pytest) and ROS 1's (facet track --bag, facet_node, and the Python
# rosbag, roscore and rospy the bag tests write and play bags with).
DEBS = build-essential cmake pkg-config \
       libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools spirv-tools \
       libeigen3-dev libpcl-dev libceres-dev libgtest-dev libgmock-dev libbenchmark-dev \
       libcli11-dev nlohmann-json3-dev libfmt-dev libpng-dev libpolyclipping-dev libglu1-mesa-dev \
       libboost-dev libembree-dev libopencv-calib3d-dev libopencv-imgproc-dev \
       clang libclang-rt-14-dev clang-format \
       python3 chromium \
       pybind11-dev python3-dev python3-numpy python3-pytest \
       libroscpp-dev librosbag-storage-dev libtf2-dev libtf2-ros-dev libsensor-msgs-dev libtf2-msgs-dev \
       libvisualization-msgs-dev libstd-srvs-dev python3-rosbag python3-rospy python3-rosmaster python3-rostest \
       python3-sensor-msgs python3-tf2-msgs python3-visualization-msgs python3-std-msgs python3-geometry-msgs \
       python3-rostopic python3-std-srvs python3-roslaunch

.PHONY: deps configure build demo test bench soak fuzz format clean

deps:
	@missing=""; for p in $(DEBS); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -z "$$missing" ]; then echo "deps: all $(words $(DEBS)) Debian packages present"; exit 0; fi; \
	echo "deps: installing:$$missing"; \
	if [ "$$(id -u)" != 0 ]; then \
	  echo "deps: need root to install them; run: sudo apt-get install -y$$missing" >&2; exit 1; fi; \
	export DEBIAN_FRONTEND=noninteractive; \
	apt-get update -q && apt-get install -y -q --no-install-recommends $$missing

configure: deps
	cmake --preset $(PRESET)

build: configure
	cmake --build --preset $(PRESET) -j $(JOBS)

# The simulation's scenarios and evaluation, then the real posed sequence (data/real/apc_shelf, 15 views
# of an RealSense SR300 on a robot arm) through facet track.
demo: build
	./build/$(PRESET)/bin/facet demo --out facet-demo
	./build/$(PRESET)/bin/facet track data/real/apc_shelf --config calib/tracker_sr300.json --depth-scale 0.0001 \
	  --state facet-demo/apc_shelf.state.json --out facet-demo/apc_shelf

test: build
	ctest --preset $(PRESET) -j $(JOBS)

bench: build
	@mkdir -p out
	@for b in build/$(PRESET)/bench/bench_*; do \
	  echo "== $$b"; $$b --benchmark_format=console --benchmark_out=out/$$(basename $$b).json --benchmark_out_format=json; \
	done
	@if [ -d build/$(PRESET)/python/facet ]; then \
	  PYTHONPATH=build/$(PRESET)/python /usr/bin/python3 bench/python_overhead.py --json out/python_overhead.json; fi

# The 10,000-view soak (ctest label "long"); figures in build/release/soak_long.json.
soak: build
	ctest --preset long

# Formats every C++ file as .clang-format says (the test format_clean checks it).
format:
	find src include tests bench fuzz ros python \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' \) -not -path 'tests/data/*' \
	  | xargs clang-format -i

# Ten minutes of new inputs per fuzz target (clang, ASan + UBSan, libFuzzer coverage): see fuzz/run.sh.
FUZZ_SECONDS ?= 600
fuzz:
	$(MAKE) build PRESET=fuzz
	fuzz/run.sh $(FUZZ_SECONDS)

clean:
	rm -rf build out
