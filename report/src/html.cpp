// Markdown to self-contained HTML through md4c: see include/fjtune/report/html.hpp.
//
// md4c (CommonMark with GitHub tables) does the Markdown. Before it runs, each image that stands
// alone on its line is checked: a missing file is replaced by a note (and listed); an SVG to be
// inlined is replaced by a placeholder HTML comment, which md4c passes through as a raw HTML
// block and which is then swapped for the SVG itself.
#include "fjtune/report/html.hpp"

#include <md4c-html.h>

#include <fstream>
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
  for (std::size_t i = 0; i < figures.size(); ++i) {
    const std::string p = placeholder(i);
    if (const std::size_t at = body.find(p); at != std::string::npos) body.replace(at, p.size(), figures[i]);
  }
  page.html = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + escape(title) +
              "</title>\n<style>\n" + kStyle + "</style>\n</head>\n<body>\n" + body + "</body>\n</html>\n";
  return page;
}

}  // namespace fjtune::report
