# Document products (larmor/document.hpp) through the host: report.html, report.figure.svg
# and report.txt in the run folder.
larmor: 1
name: documents
stages:
  report: { use: test.documents }
