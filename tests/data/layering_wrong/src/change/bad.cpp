// change may use scene, sensor, brep and core: not gpu (the projection's result is scene's), nor
// the private headers of recon.
#include "facet/gpu/projection.hpp"
#include "facet/scene/projection.hpp"
#include "recon/internal.hpp"
