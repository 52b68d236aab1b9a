#pragma once
// A B-Rep header that reaches up into the tracker: the layering check must refuse it.
#include <facet/core/error.hpp>
#include <facet/tracker/tracker.hpp>
