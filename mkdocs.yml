site_name: vl-gym
site_description: Virtual-linkage formation control, a Rust simulator behind Gymnasium environments
docs_dir: docs
site_dir: site
# Plain .html links, so that the built site also reads from disk (file://).
use_directory_urls: false
# The generator and the hooks are code, not pages; the example gallery is kept for download.
exclude_docs: |
  *.py
  __pycache__/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    primary: indigo

extra_css:
  - stylesheets/extra.css

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: false
            show_root_toc_entry: false
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            heading_level: 2
            inherited_members: true
            show_bases: false
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn

# The generated pages (environments, config keys, command line, API) are appended by docs/hooks.py.
nav:
  - Home: index.md
  - Bring your own gallery: own-gallery.md
