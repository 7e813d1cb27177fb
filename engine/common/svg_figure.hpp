#pragma once
// A small SVG figure for the reports (`rtmsk latency`, `rtmsk analyze
// delay`): a plot area with axis titles, tick labels and vertical markers
// whose labels never overlap. Labels are placed by an estimate of their
// width (12 px sans-serif: at most 7 px a character), the same estimate the
// tests check every text of a figure with, so a label that would run into
// another goes one row down, and one that would leave the figure is drawn to
// the left of its line.
#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

namespace rtmsk {

class SvgFigure {
public:
    static constexpr double kCharWidth = 7, kRowHeight = 14;

    // The plot area spans [left, width - right] x [top, height - bottom].
    SvgFigure(double width, double height, double left, double right, double top, double bottom)
        : width_(width), height_(height), left_(left), right_(right), top_(top), bottom_(bottom) {
        out_ << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
             << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    }
    double getPlotLeft() const { return left_; }
    double getPlotRight() const { return width_ - right_; }
    double getPlotTop() const { return top_; }
    double getPlotBottom() const { return height_ - bottom_; }

    static std::string escape(const std::string& text) {
        std::string s;
        for (char c : text) s += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
        return s;
    }
    static double estimateWidth(const std::string& text) { return kCharWidth * static_cast<double>(text.size()); }
    // The text, cut with "..." where it would be wider than maxWidth.
    static std::string fitText(const std::string& text, double maxWidth) {
        if (estimateWidth(text) <= maxWidth) return text;
        const auto keep = static_cast<std::size_t>(std::max(0.0, maxWidth / kCharWidth - 3));
        return text.substr(0, keep) + "...";
    }
    // A title line at the top (line 0, 1, ...), cut to the figure's width.
    void addTitleLine(int line, const std::string& text, const char* colour = "black") {
        addText(left_, 18 + kRowHeight * line, fitText(text, width_ - left_ - 4), colour);
    }

    // anchor: "start", "middle" or "end".
    void addText(double x, double y, const std::string& text, const char* colour = "black", const char* anchor = "start",
                 const char* extra = "") {
        out_ << "<text x=\"" << x << "\" y=\"" << y << "\" fill=\"" << colour << "\" text-anchor=\"" << anchor << "\"" << extra << ">"
             << escape(text) << "</text>\n";
    }
    void addLine(double x1, double y1, double x2, double y2, const char* colour, double widthPx = 1, bool dashed = false) {
        out_ << "<line x1=\"" << x1 << "\" y1=\"" << y1 << "\" x2=\"" << x2 << "\" y2=\"" << y2 << "\" stroke=\"" << colour
             << "\" stroke-width=\"" << widthPx << "\"" << (dashed ? " stroke-dasharray=\"6,4\"" : "") << "/>\n";
    }
    void addRaw(const std::string& svg) { out_ << svg; }

    // Axis titles: below the plot, and along the left (and right) edge, rotated.
    void addAxisTitles(const std::string& x, const std::string& leftY, const std::string& rightY = "") {
        addText((getPlotLeft() + getPlotRight()) / 2, height_ - 6, x, "black", "middle");
        const double mid = (getPlotTop() + getPlotBottom()) / 2;
        std::ostringstream rotateLeft, rotateRight;
        rotateLeft << " transform=\"rotate(-90 14 " << mid << ")\"";
        addText(14, mid, leftY, "black", "middle", rotateLeft.str().c_str());
        if (!rightY.empty()) {
            rotateRight << " transform=\"rotate(90 " << width_ - 14 << " " << mid << ")\"";
            addText(width_ - 14, mid, rightY, "black", "middle", rotateRight.str().c_str());
        }
    }

    // A vertical line across the plot at x, labelled at the top in the first
    // row where the label overlaps no label placed before.
    void addMarker(double x, const char* colour, const std::string& label, bool dashed = false) {
        addLine(x, getPlotTop(), x, getPlotBottom(), colour, 1.5, dashed);
        const double w = estimateWidth(label);
        const bool leftOfLine = x + 3 + w > width_ - 2;
        const double a = leftOfLine ? x - 3 - w : x + 3, b = a + w;
        int row = 0;
        for (bool clash = true; clash; ++row) {
            clash = false;
            for (const Placed& p : placed_)
                if (p.row == row && a < p.b + 4 && p.a < b + 4) clash = true;
            if (!clash) break;
        }
        placed_.push_back({a, b, row});
        addText(leftOfLine ? x - 3 : x + 3, getPlotTop() + 12 + kRowHeight * row, label, colour, leftOfLine ? "end" : "start");
    }

    std::string finish() {
        out_ << "</svg>\n";
        return out_.str();
    }

private:
    struct Placed {
        double a, b;
        int row;
    };
    double width_, height_, left_, right_, top_, bottom_;
    std::vector<Placed> placed_;
    std::ostringstream out_;
};

}  // namespace rtmsk
