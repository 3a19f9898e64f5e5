// Markdown subset to self-contained HTML: see include/fjtune/report/html.hpp.
#include "fjtune/report/html.hpp"

#include <fstream>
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

// Inline markup: `code`, **bold**, [text](href). Escapes everything else.
std::string inline_html(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    if (s[i] == '`') {
      const std::size_t e = s.find('`', i + 1);
      if (e != std::string::npos) {
        out += "<code>" + escape(s.substr(i + 1, e - i - 1)) + "</code>";
        i = e + 1;
        continue;
      }
    }
    if (s.compare(i, 2, "**") == 0) {
      const std::size_t e = s.find("**", i + 2);
      if (e != std::string::npos) {
        out += "<strong>" + inline_html(s.substr(i + 2, e - i - 2)) + "</strong>";
        i = e + 2;
        continue;
      }
    }
    if (s[i] == '[') {
      const std::size_t close = s.find("](", i);
      const std::size_t end = close == std::string::npos ? close : s.find(')', close);
      if (close != std::string::npos && end != std::string::npos && s.find('\n', i) > end) {
        out += "<a href=\"" + escape(s.substr(close + 2, end - close - 2)) + "\">" + inline_html(s.substr(i + 1, close - i - 1)) + "</a>";
        i = end + 1;
        continue;
      }
    }
    out += escape(std::string(1, s[i]));
    ++i;
  }
  return out;
}

std::vector<std::string> cells(const std::string& row) {
  std::vector<std::string> out;
  std::string t = row;
  if (!t.empty() && t.front() == '|') t.erase(0, 1);
  if (!t.empty() && t.back() == '|') t.pop_back();
  std::stringstream in(t);
  std::string c;
  while (std::getline(in, c, '|')) {
    const auto b = c.find_first_not_of(' '), e = c.find_last_not_of(' ');
    out.push_back(b == std::string::npos ? "" : c.substr(b, e - b + 1));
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

}  // namespace

HtmlPage markdown_to_html(const std::string& markdown, const std::filesystem::path& folder, const std::string& title,
                          bool inline_svg) {
  HtmlPage page;
  std::string& h = page.html;
  h = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + escape(title) +
      "</title>\n<style>\nbody{font-family:sans-serif;max-width:1250px;margin:2em auto;padding:0 1em;line-height:1.45;color:#222}\n"
      "table{border-collapse:collapse;margin:1em 0;font-size:0.92em}th,td{border:1px solid #bbb;padding:0.25em 0.6em}"
      "th{background:#eee}td.num{text-align:right;font-variant-numeric:tabular-nums}\ncode{background:#f3f3f3;padding:0 0.2em}"
      "\nfigure{margin:1em 0}figure svg{max-width:100%;height:auto}\n</style>\n</head>\n<body>\n";
  std::vector<std::string> lines;
  {
    std::stringstream in(markdown);
    std::string l;
    while (std::getline(in, l)) lines.push_back(l);
  }
  std::string paragraph;
  auto flush = [&] {
    if (!paragraph.empty()) h += "<p>" + inline_html(paragraph) + "</p>\n";
    paragraph.clear();
  };
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    if (l.empty()) {
      flush();
      continue;
    }
    if (l[0] == '#') {
      flush();
      const std::size_t level = l.find_first_not_of('#');
      const std::string tag = "h" + std::to_string(std::min<std::size_t>(level, 4));
      h += "<" + tag + ">" + inline_html(l.substr(level + 1)) + "</" + tag + ">\n";
      continue;
    }
    if (l.rfind("![", 0) == 0) {
      flush();
      const std::size_t close = l.find("](");
      const std::size_t end = l.find(')', close);
      const std::string alt = l.substr(2, close - 2), src = l.substr(close + 2, end - close - 2);
      const std::filesystem::path file = folder / src;
      if (!std::filesystem::exists(file)) {
        page.missing.push_back(src);
        h += "<p><em>(figure " + escape(src) + " missing)</em></p>\n";
      } else if (inline_svg && file.extension() == ".svg") {
        h += "<figure>" + svg_inline(file) + "<figcaption>" + escape(alt) + "</figcaption></figure>\n";
      } else {
        h += "<figure><img src=\"" + escape(src) + "\" alt=\"" + escape(alt) + "\" style=\"max-width:100%\"><figcaption>" + escape(alt) + "</figcaption></figure>\n";
      }
      continue;
    }
    if (l[0] == '|') {
      flush();
      h += "<table>\n";
      const std::vector<std::string> head = cells(l);
      std::vector<bool> numeric(head.size(), false);
      std::size_t j = i + 1;
      if (j < lines.size() && lines[j].rfind("|-", 0) == 0) {
        const std::vector<std::string> align = cells(lines[j]);
        for (std::size_t k = 0; k < align.size() && k < numeric.size(); ++k)
          numeric[k] = !align[k].empty() && align[k].back() == ':';
        ++j;
      }
      h += "<tr>";
      for (const std::string& c : head) h += "<th>" + inline_html(c) + "</th>";
      h += "</tr>\n";
      for (; j < lines.size() && !lines[j].empty() && lines[j][0] == '|'; ++j) {
        h += "<tr>";
        const std::vector<std::string> row = cells(lines[j]);
        for (std::size_t k = 0; k < row.size(); ++k)
        {
          h += k < numeric.size() && numeric[k] ? "<td class=\"num\">" : "<td>";
          h += inline_html(row[k]);
          h += "</td>";
        }
        h += "</tr>\n";
      }
      h += "</table>\n";
      i = j - 1;
      continue;
    }
    if (l.rfind("- ", 0) == 0) {
      flush();
      h += "<ul>\n";
      std::size_t j = i;
      for (; j < lines.size() && lines[j].rfind("- ", 0) == 0; ++j) {
        std::string item = lines[j].substr(2);
        while (j + 1 < lines.size() && lines[j + 1].rfind("  ", 0) == 0) {
          item += ' ';
          item.append(lines[++j], 2, std::string::npos);
        }
        h += "<li>" + inline_html(item) + "</li>\n";
      }
      h += "</ul>\n";
      i = j - 1;
      continue;
    }
    paragraph += (paragraph.empty() ? "" : " ") + l;
  }
  flush();
  h += "</body>\n</html>\n";
  return page;
}

}  // namespace fjtune::report
