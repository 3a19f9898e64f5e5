#pragma once
// The reports are written once in Markdown (CommonMark with GitHub pipe tables) and turned into
// one HTML file by md4c. An image alone on its line, ![alt](file.svg), whose SVG exists in the
// folder is inlined (so the file reads offline); a missing one is listed in `missing` and noted
// in the page.
#include <filesystem>
#include <string>
#include <vector>

namespace fjtune::report {

struct HtmlPage {
  std::string html;
  std::vector<std::string> missing;  // image files referenced but absent
};

// inline_svg = false links the images instead (<img src>), for a page that lives beside its figures.
HtmlPage markdown_to_html(const std::string& markdown, const std::filesystem::path& folder, const std::string& title,
                          bool inline_svg = true);

}  // namespace fjtune::report
