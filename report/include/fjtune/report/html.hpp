#pragma once
// The reports are written once, in the small Markdown subset fjtune emits, and turned into one
// self-contained HTML file: headings (#, ##, ###), paragraphs, bullet lists (- ), pipe tables,
// inline `code`, **bold**, [links](href) and images ![alt](file.svg). An SVG image that exists in
// the folder is inlined (so the file reads offline); a missing one is listed in `missing`.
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
