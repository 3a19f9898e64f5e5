// Markdown to self-contained HTML through md4c: see include/fjtune/report/html.hpp.
//
// md4c (CommonMark with GitHub tables) does the Markdown. Before it runs, each image that stands
// alone on its line is checked: a missing file is replaced by a note (and listed); an SVG to be
// inlined is replaced by a placeholder HTML comment, which md4c passes through as a raw HTML
// block and which is then swapped for the SVG itself.
#include "fjtune/report/html.hpp"

#include <fmt/format.h>
#include <md4c-html.h>

#include <cctype>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

namespace fjtune::report {
namespace {

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string svg_inline(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  std::string svg = s.str();
  const std::size_t start = svg.find("<svg");
  return start == std::string::npos ? "" : svg.substr(start);
}

std::string placeholder(std::size_t i) { return "<!--fjtune-figure-" + std::to_string(i) + "-->"; }

void append_output(const MD_CHAR* text, MD_SIZE size, void* userdata) {
  static_cast<std::string*>(userdata)->append(text, size);
}

constexpr const char* kStyle =
    "body{font-family:sans-serif;max-width:1250px;margin:2em auto;padding:0 1em;line-height:1.45;color:#222}\n"
    "table{border-collapse:collapse;margin:1em 0;font-size:0.92em}th,td{border:1px solid #bbb;padding:0.25em 0.6em}"
    "th{background:#eee}td[align=right]{font-variant-numeric:tabular-nums}\ncode{background:#f3f3f3;padding:0 0.2em}\n"
    "figure{margin:1em 0}figure svg,img{max-width:100%;height:auto}\n";

}  // namespace

namespace {

// Each heading gets the id GitHub gives it (its text without tags, lower case, every character
// but letters, digits, '-', '_' and spaces dropped, spaces as '-'; a repeat gets -1, -2, ...), so that
// a report's links to its sections (#5-the-contest-...) work in report.html as in report.md.
std::string with_heading_ids(const std::string& html) {
  static const std::regex heading(R"(<h([1-6])>([\s\S]*?)</h\1>)");
  std::map<std::string, int> seen;
  std::string out;
  auto from = html.cbegin();
  for (std::sregex_iterator it(html.begin(), html.end(), heading), end; it != end; ++it) {
    const std::smatch& m = *it;
    std::string text = std::regex_replace(m[2].str(), std::regex("<[^>]*>"), "");
    for (const auto& [entity, ch] : {std::pair{"&amp;", "&"}, {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#39;", "'"}})
      for (std::size_t at; (at = text.find(entity)) != std::string::npos;) text.replace(at, std::string(entity).size(), ch);
    std::string slug;
    for (unsigned char c : text) {
      if (std::isalnum(c) || c == '-' || c == '_') slug += static_cast<char>(std::tolower(c));
      else if (c == ' ') slug += '-';
      else if (c >= 0x80) slug += static_cast<char>(c);  // non-ASCII bytes kept (GitHub keeps letters such as é)
    }
    const int n = seen[slug]++;
    if (n > 0) slug += fmt::format("-{}", n);
    out.append(from, m[0].first);
    out += fmt::format("<h{0} id=\"{1}\">{2}</h{0}>", m[1].str(), slug, m[2].str());
    from = m[0].second;
  }
  out.append(from, html.cend());
  return out;
}

}  // namespace

HtmlPage markdown_to_html(const std::string& markdown, const std::filesystem::path& folder, const std::string& title,
                          bool inline_svg) {
  HtmlPage page;
  // Figures on their own line: checked, and the SVGs to inline set aside.
  static const std::regex image_line(R"(^[ \t]*!\[([^\]\n]*)\]\(([^)\s]+)\)[ \t]*$)");
  std::vector<std::string> figures;
  std::string source;
  {
    std::istringstream in(markdown);
    std::string line;
    while (std::getline(in, line)) {
      std::smatch m;
      if (std::regex_match(line, m, image_line)) {
        const std::string alt = m[1], src = m[2];
        const std::filesystem::path file = folder / src;
        if (!std::filesystem::exists(file)) {
          page.missing.push_back(src);
          line = "\n<p><em>(figure " + escape(src) + " missing)</em></p>\n";
        } else if (inline_svg && file.extension() == ".svg") {
          figures.push_back("<figure>" + svg_inline(file) + "<figcaption>" + escape(alt) + "</figcaption></figure>");
          line = "\n" + placeholder(figures.size() - 1) + "\n";
        }
      }
      source += line + "\n";
    }
  }

  std::string body;
  md_html(source.data(), static_cast<MD_SIZE>(source.size()), append_output, &body,
          MD_FLAG_TABLES | MD_FLAG_STRIKETHROUGH, 0);
  body = with_heading_ids(body);
  for (std::size_t i = 0; i < figures.size(); ++i) {
    const std::string p = placeholder(i);
    if (const std::size_t at = body.find(p); at != std::string::npos) body.replace(at, p.size(), figures[i]);
  }
  page.html = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + escape(title) +
              "</title>\n<style>\n" + kStyle + "</style>\n</head>\n<body>\n" + body + "</body>\n</html>\n";
  return page;
}

}  // namespace fjtune::report
