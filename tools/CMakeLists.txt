# Developer tools: example-flight generator.
