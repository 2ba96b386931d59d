#include "client/cli/resume_check.h"

#include <google/protobuf/text_format.h>
#include <google/protobuf/util/field_comparator.h>
#include <google/protobuf/util/message_differencer.h>

#include <vector>

namespace perch::cli {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::util::MessageDifferencer;

// The text of one field's value in `msg` (a repeated field's element when index >= 0).
std::string ValueText(const Message& msg, const FieldDescriptor* field, int index) {
  std::string out;
  google::protobuf::TextFormat::Printer printer;
  printer.SetSingleLineMode(true);
  printer.PrintFieldValueToString(msg, field, index, &out);
  if (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// Records "path: old in the interrupted run, new now" for each leaf that differs.
class Recorder : public MessageDifferencer::Reporter {
 public:
  explicit Recorder(std::vector<std::string>* lines) : lines_(lines) {}

  void ReportAdded(const Message&, const Message& m2,
                   const std::vector<MessageDifferencer::SpecificField>& path) override {
    lines_->push_back(Path(path) + ": not set in the interrupted run, " + Value(m2, path, true) +
                      " now");
  }
  void ReportDeleted(const Message& m1, const Message&,
                     const std::vector<MessageDifferencer::SpecificField>& path) override {
    lines_->push_back(Path(path) + ": " + Value(m1, path, false) +
                      " in the interrupted run, not set now");
  }
  void ReportModified(const Message& m1, const Message& m2,
                      const std::vector<MessageDifferencer::SpecificField>& path) override {
    if (!path.empty() && path.back().field &&
        path.back().field->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      return;  // its differing leaves are reported one by one
    }
    lines_->push_back(Path(path) + ": " + Value(m1, path, false) + " in the interrupted run, " +
                      Value(m2, path, true) + " now");
  }

 private:
  static std::string Path(const std::vector<MessageDifferencer::SpecificField>& path) {
    std::string out;
    for (const auto& f : path) {
      if (!f.field) continue;
      out += (out.empty() ? "" : ".") + f.field->name();
      if (f.field->is_repeated() && f.index >= 0) out += "[" + std::to_string(f.index) + "]";
    }
    return out;
  }
  // The leaf's value: the reporter hands the messages holding the leaf field (its parent
  // on each side, indexed by the side's own indices).
  static std::string Value(const Message& parent,
                           const std::vector<MessageDifferencer::SpecificField>& path,
                           bool second) {
    if (path.empty() || !path.back().field) return "?";
    const auto& leaf = path.back();
    if (leaf.field->containing_type() != parent.GetDescriptor()) return "?";
    if (leaf.field->is_repeated()) {
      const int n = parent.GetReflection()->FieldSize(parent, leaf.field);
      const int index = second && leaf.new_index >= 0 ? leaf.new_index : leaf.index;
      if (index < 0 || index >= n) return "?";
      return ValueText(parent, leaf.field, index);
    }
    return ValueText(parent, leaf.field, -1);
  }
  std::vector<std::string>* lines_;
};

}  // namespace

std::string DescribeSweepDifferences(const perch::v1::SweepSpec& interrupted,
                                     const perch::v1::SweepSpec& given, int max_fields) {
  std::vector<std::string> lines;
  Recorder recorder(&lines);
  MessageDifferencer differencer;
  differencer.ReportDifferencesTo(&recorder);
  if (differencer.Compare(interrupted, given)) return "";
  std::string out;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (static_cast<int>(i) == max_fields) {
      out += "\n  ... (" + std::to_string(lines.size() - i) + " more)";
      break;
    }
    out += "\n  " + lines[i];
  }
  if (out.empty()) out = "\n  (the resolved sweeps differ)";
  return out;
}

}  // namespace perch::cli
