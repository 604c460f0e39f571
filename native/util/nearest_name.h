// "Did you mean ...?" for a misspelt name: the calibration's fields, the Python keywords.
#pragma once

#include <string>
#include <vector>

namespace meshcap {

// Edit distance (insertions, deletions, substitutions, adjacent swaps), case-insensitive.
size_t EditDistance(const std::string& a, const std::string& b);

// The candidate nearest `name`, two edits away at most (and fewer than the candidate's length:
// no "x" for "y"); "" when none is.
std::string NearestName(const std::string& name, const std::vector<std::string>& candidates);

}  // namespace meshcap
