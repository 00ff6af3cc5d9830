"""The canonical representation and the CNN: canonicalisation, illumination channel, model, training, evaluation."""
