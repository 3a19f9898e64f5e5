// The report library's Markdown to HTML (md4c), and the documentation it must render.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "fjtune/report/html.hpp"

namespace fs = std::filesystem;

namespace {

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

// The Markdown of the reports through md4c: tables (with an escaped pipe), inline markup, an SVG
// inlined, a missing figure listed and noted, raw text escaped.
TEST(Html, MarkdownBecomesOneSelfContainedPage) {
  const fs::path dir = fs::temp_directory_path() / "fjtune_html_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "fig.svg") << "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\"><rect/></svg>\n";
  const std::string md =
      "# Title\n\nA `code` and **bold** [link](sub/report.html), 1 < 2.\n\n"
      "| a | b |\n|---|---:|\n| x \\| y | 1.5 |\n\n- one\n- two\n\n![the figure](fig.svg)\n\n![gone](nothere.svg)\n";
  const fjtune::report::HtmlPage page = fjtune::report::markdown_to_html(md, dir, "T & co");
  const std::string& h = page.html;
  EXPECT_NE(h.find("<title>T &amp; co</title>"), std::string::npos);
  EXPECT_NE(h.find("<h1 id=\"title\">Title</h1>"), std::string::npos) << h;
  EXPECT_NE(h.find("<code>code</code>"), std::string::npos);
  EXPECT_NE(h.find("<strong>bold</strong>"), std::string::npos);
  EXPECT_NE(h.find("<a href=\"sub/report.html\">link</a>"), std::string::npos);
  EXPECT_NE(h.find("1 &lt; 2"), std::string::npos);
  EXPECT_NE(h.find("<td>x | y</td>"), std::string::npos) << h;
  EXPECT_NE(h.find("<td align=\"right\">1.5</td>"), std::string::npos) << h;
  EXPECT_NE(h.find("<li>two</li>"), std::string::npos);
  EXPECT_NE(h.find("<figure><svg xmlns=\"http://www.w3.org/2000/svg\"><rect/></svg>\n<figcaption>the figure</figcaption></figure>"),
            std::string::npos) << h;
  EXPECT_EQ(h.find("<?xml"), std::string::npos);
  EXPECT_NE(h.find("(figure nothere.svg missing)"), std::string::npos);
  EXPECT_EQ(page.missing, std::vector<std::string>{"nothere.svg"});
  // Linked instead of inlined, for a page that lives beside its figures.
  const std::string linked = fjtune::report::markdown_to_html(md, dir, "T", false).html;
  EXPECT_NE(linked.find("<img src=\"fig.svg\" alt=\"the figure\">"), std::string::npos) << linked;
  fs::remove_all(dir);
}

// Headings carry GitHub's ids, so that a report's contents line links to its sections in
// report.html as on GitHub: tags and punctuation dropped, spaces as '-', a repeat numbered.
TEST(Html, HeadingsHaveTheIdsGitHubGivesThem) {
  const std::string md = "## 5. The contest: PI against `SMC`, (docs/model.md) & co\n\n## Summary\n\ntext\n\n## Summary\n";
  const std::string h = fjtune::report::markdown_to_html(md, fs::temp_directory_path(), "T").html;
  EXPECT_NE(h.find("<h2 id=\"5-the-contest-pi-against-smc-docsmodelmd--co\">"), std::string::npos) << h;
  EXPECT_NE(h.find("<h2 id=\"summary\">Summary</h2>"), std::string::npos) << h;
  EXPECT_NE(h.find("<h2 id=\"summary-1\">Summary</h2>"), std::string::npos) << h;
}

// docs/config.md (generated, see Cli.ConfigReferenceInDocsIsCurrent): every row of its tables
// renders with five cells, so no bare | in a type or a meaning splits one.
TEST(Html, ConfigReferenceTablesRenderWithFiveCells) {
  const std::string md = read(fs::path(FJTUNE_SOURCE_DIR) / "docs/config.md");
  const std::string html = fjtune::report::markdown_to_html(md, fs::temp_directory_path(), "config").html;
  std::size_t rows = 0;
  for (std::size_t at = 0; (at = html.find("<tr>", at)) != std::string::npos; ++at) {
    const std::string row = html.substr(at, html.find("</tr>", at) - at);
    std::size_t cells = 0;
    for (const char* tag : {"<td", "<th"})
      for (std::size_t p = 0; (p = row.find(tag, p)) != std::string::npos; ++p) ++cells;
    EXPECT_EQ(cells, 5u) << row;
    ++rows;
  }
  EXPECT_GT(rows, 150u);
  // A choice of words keeps its | inside the cell.
  EXPECT_NE(html.find("<td>rk4 | cvode</td>"), std::string::npos);
}
