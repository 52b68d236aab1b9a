// Two re-wraps that lose the code (check_rewraps.py must refuse both) and two that keep it.
void f() {
  try {
    g();
  } catch (const Error& e) {
    throw Error(fmt::format("f: {}", e.what()));
  }
  try {
    g();
  } catch (const facet::Error& err) {
    if (err.code() == ErrorCode::kRefused) throw;
    throw Error(err.what(), ErrorCode::kInvalidFile, err.where());
  }
  try {
    g();
  } catch (const Error& e) {
    throw e.withContext("f: {braces in a string}");
  }
}
